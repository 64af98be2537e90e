"""The report of a results folder: one standalone HTML file, and the files it is made of.

`write_report(results)` writes into the results folder:
- `report.html`: the solver summary, the 3-D animation (`spacetime.views.view.animation_html`, in an
  iframe: it plays from the file alone, with no server and no network), the plots (embedded as
  PNG data), the Floquet multipliers and links to the folder's files;
- `plots/NAME.png` for each plot of `spacetime.views.plots.PLOTS`, for papers;
- `trajectory.mot`, the OpenSim motion file (`spacetime.io.export`).
Each file is written under a temporary name and renamed into place.
"""

from __future__ import annotations

import base64
import html
import math
import pathlib

from spacetime.errors import SpacetimeError

REPORT = "report.html"


def _number(value, digits: int = 6, unit: str = "") -> str:
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, (int, float)):
        text = f"{value:.{digits}g}"
        return f"{text} {unit}".strip()
    return html.escape(str(value))


def summary_rows(results) -> list[tuple[str, str]]:
    """(label, value) lines of the solver or simulation summary."""
    m = results.metadata
    rows = [("problem", _number(m.get("problem"))), ("kind", m["kind"]), ("status", _number(m["status"])),
            ("success", _number(m["success"]))]
    if m["kind"] in ("solve", "multiphase"):
        rows += [("iterations", _number(m["iterations"])), ("solve time", _number(m["solve_time_s"], 3, "s")),
                 ("objective", _number(m["objective"], 6)),
                 ("max constraint violation", _number(m["max_constraint_violation"], 3)),
                 *_actuation_rows(results)]
    else:
        rows += [("heel strikes simulated", f"{m.get('steps_taken')} of {m.get('steps')}"),
                 ("message", _number(m.get("message"))), ("trajectory", _number(m.get("trajectory_source")))]
    periodic = m.get("periodic", m["kind"] != "multiphase")  # folders from before `periodic`: as they were shown
    rows.append(("period" if periodic else "duration", _number(m.get("duration_s", m.get("period_s")), 6, "s")))
    if "step_length_m" in m:  # a walker's (every version 1 folder has the key, null without a walker)
        rows.append(("step length", _number(m["step_length_m"], 6, "m")))
    for phase in m.get("phases") or []:
        rows.append((f"phase {html.escape(phase['name'])}",
                     f"from {phase['start_s']:.4g} s for {phase.get('duration_s', phase.get('period_s')):.4g} s; objective "
                     f"{_number(phase['objective'], 4)}, {_actuation(results, phase)}"))
    if m.get("slope_rad") is not None:
        rows.append(("slope", f"{m['slope_rad']:.6g} rad ({math.degrees(m['slope_rad']):.4g} deg)"))
    rows.append(("nodes", _number(m["nodes"])))
    if "limit_cycle" not in m:  # no walker: nothing is searched, nothing to say
        return rows
    cycle = m.get("limit_cycle") or {}
    if m["kind"] == "multiphase":
        kind = html.escape(cycle.get("kind") or "")
        if cycle.get("found"):
            verdict = "stable" if m.get("stable") else "unstable"
            rows.append((f"periodic stride ({kind})", f"period {cycle['period_s']:.6g} s, {verdict}; its start is "
                                                      f"{cycle['distance_from_initial_state']:.2g} (rad, rad/s) "
                                                      "from the solved one"))
        else:
            rows.append((f"periodic stride ({kind})", _number(cycle.get("reason") or "none")))
    elif cycle.get("found"):
        verdict = "stable" if m.get("stable") else "unstable"
        rows.append(("passive limit cycle", f"period {cycle['period_s']:.6g} s, step {cycle['step_length_m']:.6g} m, "
                                            f"{verdict}"))
        if cycle.get("distance_from_initial_state") is not None and m["kind"] == "solve":
            rows.append(("distance of this gait from it", _number(cycle["distance_from_initial_state"], 2,
                                                                  "(rad, rad/s)")))
    else:
        rows.append(("passive limit cycle", _number(cycle.get("reason") or "none")))
    return rows


def _actuation(results, phase=None) -> str:
    """"max |torque| X N m" (revolute joints), "max |force| X N" (prismatic), or both, over a phase
    or the whole motion (see `results.actuation_summary` for the end nodes of finite differences)."""
    from spacetime.io.summaries import actuation_summary

    m = results.metadata
    record = m if phase is None else phase
    try:
        trajectory = results.trajectory if phase is None else results.phase(phase["name"])
        impacts = m.get("slope_rad") is not None and m.get("periodic", True)  # a walker's periodic step
        nodes = record.get("dynamics_nodes")
        return html.escape(actuation_summary(trajectory, nodes if isinstance(nodes, list) else None,
                                             bool(impacts) or phase is not None))
    except (IndexError, KeyError, TypeError, ValueError, SpacetimeError):  # a damaged record: its number
        return f"max |torque| {_number(record.get('max_abs_torque'), 3, 'N m')}"


def _actuation_rows(results) -> list[tuple[str, str]]:
    """One summary row: ("max |torque|", "3.2 N m"), ("max |force|", "12 N"), or both in one row."""
    words = _actuation(results)
    label, bar, value = words.rpartition("| ")
    if not bar:
        return [("actuation", words)]
    return [("largest actuation", words)] if ", max |" in words else [(label + "|", value)]


def _stability_section(results) -> str:
    """The Floquet multipliers of a walker's limit cycle; nothing for a motion without a walker."""
    if "floquet_multipliers" not in results.metadata:
        return ""
    return f"<h2>Stability</h2>{_multiplier_rows(results)}"


def _multiplier_rows(results) -> str:
    multipliers = results.floquet_multipliers
    if multipliers is None:
        return "<p>No limit cycle, so no Floquet multipliers.</p>"
    cycle = results.metadata.get("limit_cycle") or {}
    which = (f"<p>Of the periodic stride's return map ({html.escape(cycle['kind'])}).</p>"
             if results.metadata["kind"] == "multiphase" and cycle.get("kind") else "")
    lines = "".join(f"<tr><td>{z.real:+.6f} {z.imag:+.6f}i</td><td>{abs(z):.6f}</td></tr>" for z in multipliers)
    return f"{which}<table><tr><th>multiplier</th><th>magnitude</th></tr>{lines}</table>"


def report_html(results, model=None, *, steps: int | None = None, plots: dict[str, bytes] | None = None,
                grf=None) -> str:
    """The report page (standalone: the animation, the plots and the data are all inside); `grf`: a
    reference ground-reaction-force file for the feet's forces (`spacetime.views.plots.reference_grf`)."""
    from spacetime.views import plots as plotting
    from spacetime.io.models import results_model
    from spacetime.views.motion import check_steps
    from spacetime.views.page import animation_page

    if steps is not None:  # a request beyond the bound is the user's to fix, not a missing animation
        check_steps(steps)
    m = results.metadata
    title = f"{m.get('problem') or 'results'}: {m['status']}"
    try:
        scene, played = animation_page(results, model if model is not None else results_model(results),
                                       steps=steps, title=title)
        walked = (f"{played.steps} consecutive steps of the periodic gait along the slope; the legs swap roles at "
                  "each heel strike. " if played.step_length is not None else "")
        note = f"<p class=note>{html.escape(played.note)}</p>" if played.note else ""
        forces = ""
        if played.force_scale is not None:
            from spacetime.views.page import friction_text, scene_summary
            from spacetime.views.scene import legend_text

            summary = scene_summary(played)
            forces = (" Contact forces: green arrows from the contact frames, the grey arrow "
                      f"{html.escape(legend_text(summary['reference_force_N'], played.force_scale))}.")
            if played.friction:
                forces += (f" Friction cones (blue, apex at the contact): {html.escape(friction_text(played.friction))}"
                           "; an arrow leaves its cone through the side only where friction is violated.")
        animation = (f'<iframe id="animation" title="3-D animation" srcdoc="{html.escape(scene, quote=True)}">'
                     f"</iframe><p class=caption>{walked}Real time; controls (play, pause, reset, time, time "
                     "scale) at the top right. Torques: discs at the actuated joints, red positive, blue "
                     f"negative, radius proportional to |torque|.{forces}</p>{note}")
    except SpacetimeError as exc:
        animation = f"<p class=note>No 3-D animation: {html.escape(str(exc))}</p>"
    if plots is None:
        plots = {name: plotting.png_bytes(figure) for name, figure in plotting.figures(results, grf).items()}
    note = plotting.model_note(results) if any(name.startswith("muscle_") for name in plots) else ""
    model_note = f"<p class=note id=model-note>{html.escape(note)}</p>" if note else ""
    figures = "".join(
        f'<figure><img id="plot-{name}" alt="{html.escape(what)}" src="data:image/png;base64,'
        f'{base64.b64encode(plots[name]).decode()}"><figcaption>{html.escape(what)}</figcaption></figure>'
        for name, what in plotting.PLOTS.items() if name in plots)
    rows = "".join(f"<tr><th>{label}</th><td>{value}</td></tr>" for label, value in summary_rows(results))
    files = "".join(f'<li><a href="{name}">{name}</a></li>' for name in _folder_files(results)
                    if (results.folder / name).is_file())
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>
<style>
body {{font-family: sans-serif; margin: 1.5em auto; padding: 0 1em; max-width: 1000px; color: #222;}}
table {{border-collapse: collapse; margin: 0.5em 0 1em;}}
th, td {{text-align: left; padding: 0.2em 0.8em; border-bottom: 1px solid #ddd; font-weight: normal;}}
th {{color: #555;}}
iframe {{width: 100%; height: 480px; border: 1px solid #ccc; box-sizing: border-box;}}
figure {{display: inline-block; margin: 0.5em; vertical-align: top;}}
figure img {{max-width: 480px;}}
figcaption, .caption {{font-size: 0.9em; color: #555;}}
.note {{color: #a33;}}
</style></head><body>
<h1>{html.escape(title)}</h1>
<h2>Summary</h2><table id="summary">{rows}</table>
<h2>Motion</h2>{animation}
<h2>Plots</h2>{model_note}<div id="plots">{figures}</div>
{_stability_section(results)}
<h2>Files</h2><ul>{files}</ul>
<p class=caption>Written by spacetime {html.escape(str(m.get('versions', {}).get('spacetime', '')))}.</p>
</body></html>
"""


def _folder_files(results) -> list[str]:
    from spacetime.io.export import MOTION_FILE
    from spacetime.views.plots import plots_for
    from spacetime.io.folders import FILES

    return [*FILES, MOTION_FILE, *(f"plots/{name}.png" for name in plots_for(results))]


def write_report(results, model=None, *, steps: int | None = None, grf=None) -> pathlib.Path:
    """Write trajectory.mot, plots/*.png and report.html into the results folder; returns the report's path.

    Without a model (none given, and none the results record), the report has no 3-D animation
    and no motion file is written; it says why. `grf`: a reference ground-reaction-force file
    (.xml ExternalLoads, or .mot/.sto) drawn against the smooth contacts' foot forces (default:
    the file the problem's contact-force tracking read, if any).
    """
    from spacetime.views import plots as plotting
    from spacetime.io.export import MOTION_FILE, write_opensim_motion
    from spacetime._files import write_file
    from spacetime.io.models import results_model
    from spacetime.model.model import Model

    if grf is not None and "ground_reaction_forces" not in plotting.plots_for(results):
        from spacetime.errors import ResultsError

        raise ResultsError(f"{results.folder}: --grf {grf}: these results have no smooth contacts (a "
                           "smooth_contacts force element) whose foot forces a reference could be drawn against")
    if model is None:
        try:
            model = results_model(results)
        except SpacetimeError:
            model = None  # report_html says why
    if model is not None:
        stance = model if isinstance(model, Model) else model.model  # a system's model: the trajectory's coordinates
        write_opensim_motion(results.folder / MOTION_FILE, results.trajectory, stance)
    folder = results.folder / "plots"
    folder.mkdir(exist_ok=True)
    plots = {}
    for name, figure in plotting.figures(results, grf).items():
        plots[name] = plotting.png_bytes(figure)
        write_file(folder / f"{name}.png", plots[name])
    return write_file(results.folder / REPORT, report_html(results, model, steps=steps, plots=plots, grf=grf))
