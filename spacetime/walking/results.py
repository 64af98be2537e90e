"""A walker's part of a results folder: the fields a Walker adds to a solve's result.json (its
`result_fields` and `stride_fields` hooks call these), and the results of a forward simulation.

A walker's fields (format version 2; in version 1 every folder had them, null without a walker):
`step_length_m` (along the slope, stance foot to the landing swing foot), `slope_rad`,
`floquet_multipliers` (of the passive limit cycle found by Newton shooting from `initial_state`:
[real, imag] pairs, largest magnitude first; null when no cycle was found), `stable` (all
multipliers inside the unit circle; null without a cycle), `limit_cycle` {found, searched (false
when the search did not fit: a failed solve, a motion that is not periodic, or an actuated gait,
whose torques are PASSIVE_TORQUE or more; `reason` says which), reason (why not, or null),
period_s, step_length_m, initial_state, distance_from_initial_state (max |x* - x0|, rad and rad/s:
how far the passive gait is from this one), residual, iterations}. A multiphase folder's
`step_length_m` is the sum of the steps, its `floquet_multipliers`, `stable` and `limit_cycle`
those of the periodic stride's return map (`limit_cycle.kind` "passive" or "open-loop torque
replay", `periods_s` and `step_lengths_m` per step, or the reason there is none; see
`spacetime.walking.limit_cycle.stride_stability`), and each phase has `step_length_m` and
`slope_rad`. A simulation (`kind` "simulate") adds `steps` (asked for), `steps_taken`,
`message`, `simulation_initial_state`, `heel_strikes` (per step: period_s, step_length_m, q and v
just after the strike) and `trajectory_source` (which step the trajectory is); its `period_s` is
the step's, `periodic` whether that step is the limit cycle's.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from spacetime.errors import SpacetimeError
from spacetime.io.metadata import column_units, now, state, versions
from spacetime.io.models import model_record, system_record
from spacetime.io.results import FORMAT, FORMAT_VERSION, UNITS as IO_UNITS, Trajectory, units_of
from spacetime.io.summaries import force_words
from spacetime.walking.limit_cycle import PASSIVE_TORQUE, StrideStability, find_limit_cycle, stride_stability
from spacetime.walking.simulate import simulate_step

UNITS = {"step_length_m": "m", "slope_rad": "rad", "period_s": "s"}
# The keys of a walker's solve folders (beside spacetime.io.results.REQUIRED_KEYS)
REQUIRED_KEYS = ("step_length_m", "slope_rad", "floquet_multipliers", "stable", "limit_cycle")
CYCLE_SAMPLES = 201  # samples of a simulated step written as the trajectory: 3.7 ms apart at 0.73 s


def multipliers(values: np.ndarray) -> list[list[float]]:
    """Floquet multipliers as result.json records them: [real, imaginary] pairs."""
    return [[float(z.real), float(z.imag)] for z in np.asarray(values, dtype=complex)]


def limit_cycle_summary(walker, q0, v0) -> dict[str, Any]:
    """The passive limit cycle nearest (q0, v0), or why there is none, as result.json records it."""
    try:
        cycle = find_limit_cycle(walker, q0, v0)
    except SpacetimeError as exc:
        return {"found": False, "reason": str(exc), "cycle": None}
    x0 = np.concatenate([np.ravel(q0), np.ravel(v0)])
    distance = float(np.abs(np.concatenate([cycle.q, cycle.v]) - x0).max())
    return {"found": True, "reason": None, "period_s": cycle.period, "step_length_m": cycle.step_length,
            "initial_state": state(cycle.q, cycle.v), "distance_from_initial_state": distance,
            "residual": cycle.residual, "iterations": cycle.iterations,
            "floquet_multipliers": multipliers(cycle.floquet_multipliers), "stable": cycle.stable,
            "cycle": cycle}


def cycle_fields(summary: dict[str, Any]) -> dict[str, Any]:
    """floquet_multipliers, stable and limit_cycle for result.json, from `limit_cycle_summary`."""
    record = {key: value for key, value in summary.items() if key not in ("cycle", "floquet_multipliers", "stable")}
    return {"floquet_multipliers": summary.get("floquet_multipliers"), "stable": summary.get("stable"),
            "limit_cycle": record}


def step_length(walker, q_end) -> float:
    """The step's length along the slope (m): the swing foot's x at the end of the step."""
    return float(np.array(walker.swing_foot_position(q_end)).ravel()[0])


def solve_fields(walker, solution, *, periodic: bool, stability: bool = True, model=None,
                 phase: bool = False) -> dict[str, Any]:
    """A walker's fields of a solve's result.json (`Walker.result_fields`): the step length and
    slope, and (not for a phase of a multiphase motion) the passive limit cycle from the
    solution's first node, searched only for a successful, periodic and passive gait (every
    torque below PASSIVE_TORQUE); otherwise the record says why it was not searched."""
    fields = {"step_length_m": step_length(walker, solution.q[-1]), "slope_rad": walker.slope,
              "units": {"step_length_m": "m", "slope_rad": "rad"}}
    if phase:
        return fields
    if not solution.success:
        reason = f"not searched: the solve did not succeed ({solution.status})"
    elif not stability:
        reason = "not searched (stability analysis off)"
    elif not periodic:
        reason = "not searched: the motion is not periodic (no periodicity constraint)"
    elif solution.max_abs_torque >= PASSIVE_TORQUE:
        units = column_units(model or walker, solution.actuated)
        largest = force_words(solution.tau[list(solution.dynamics_nodes)], units["tau"])
        reason = (f"not searched: the gait is actuated ({largest}; passive below {PASSIVE_TORQUE:g}), and a "
                  "passive limit cycle is a gait without torques")
    else:
        reason = None
    cycle = ({"found": False, "searched": False, "cycle": None, "reason": reason} if reason is not None
             else {"searched": True, **limit_cycle_summary(walker, solution.q[0], solution.v[0])})
    return {**fields, **cycle_fields(cycle)}


def stride_fields(solution, walkers, stability=True) -> dict[str, Any]:
    """A walker's fields of a multiphase result.json (`Walker.stride_fields`): the sum of the
    steps (null unless every phase has a walker) and the periodic stride's Floquet multipliers
    (`stability`: True computes them, `stride_stability`; False skips them; or a StrideStability)."""
    steps = [None if w is None else step_length(w, p.q[-1]) for w, p in zip(walkers, solution.phases)]
    fields = {"step_length_m": None if None in steps else float(sum(steps)), "units": {"step_length_m": "m"}}
    if stability is True:
        stability = stride_stability(solution, walkers)
    if isinstance(stability, StrideStability):
        return {**fields, "floquet_multipliers": None if stability.cycle is None else
                multipliers(stability.floquet_multipliers), "stable": stability.stable,
                "limit_cycle": stability.as_dict()}
    return {**fields, **cycle_fields({"found": False, "reason": "not searched (stability analysis off)",
                                      "cycle": None})}


def simulation_results(simulation, walker, *, steps: int | None = None, command: list[str] | None = None,
                       samples: int = CYCLE_SAMPLES) -> tuple[dict[str, Any], Trajectory]:
    """result.json's metadata and a trajectory for a passive forward simulation.

    The limit cycle is searched from the state after the last heel strike. The trajectory is the
    limit cycle's step, `samples` instants from heel strike to heel strike; without a cycle, the
    last simulated step (time shifted to start at 0); without any step, empty.
    """
    last = simulation.steps[-1] if simulation.steps else None
    if last is None:
        cycle = {"found": False, "cycle": None, "reason": f"no step was completed ({simulation.message})"}
    else:
        cycle = limit_cycle_summary(walker, last.q_after_strike, last.v_after_strike)
    if cycle["found"]:
        found = cycle["cycle"]
        step = simulate_step(walker, found.q, found.v, samples=samples)
        source = "the limit cycle's step (found by Newton shooting from the last heel strike)"
        period, step_length, initial = found.period, found.step_length, state(found.q, found.v)
    elif last is not None:
        start = simulation.steps[-2] if len(simulation.steps) > 1 else None
        q_start, v_start = ((start.q_after_strike, start.v_after_strike) if start is not None
                            else (simulation.q0, simulation.v0))
        step = simulate_step(walker, q_start, v_start, samples=samples)
        source = "the last simulated step (no limit cycle was found)"
        period, step_length, initial = last.period, last.step_length, state(q_start, v_start)
    else:
        step, source, period, step_length, initial = None, "none (no step was completed)", None, None, None
    model = walker.model
    if step is not None:
        t, q, v = step.t - step.t[0], step.q, step.v
        forward = model.forward_dynamics  # once: each access checks the model and looks up its function
        a = np.array([np.array(forward(qk, vk, np.zeros(model.nv))).ravel()
                      for qk, vk in zip(q, v)]).reshape(len(t), model.nv)
    else:
        t, q, v, a = np.zeros(0), np.zeros((0, model.nq)), np.zeros((0, model.nv)), np.zeros((0, model.nv))
    trajectory = Trajectory(t=t, q=q, v=v, a=a, tau=np.zeros((len(t), 0)),
                            joint_names=list(model.joint_names), actuated=[], units=column_units(model, []))
    metadata = {
        "format": FORMAT, "format_version": FORMAT_VERSION, "kind": "simulate", "created": now(),
        "problem": "passive-walker", "status": simulation.status.value,
        "success": bool(simulation.completed and cycle["found"]), "message": simulation.message,
        "steps": steps if steps is not None else len(simulation.steps), "steps_taken": len(simulation.steps),
        "duration_s": period, "periodic": bool(cycle["found"]), "period_s": period,
        "step_length_m": step_length, "slope_rad": walker.slope,
        "gravity": np.asarray(model.gravity, dtype=float), "initial_state": initial,
        **cycle_fields(cycle), "trajectory_source": source,
        "simulation_initial_state": state(simulation.q0, simulation.v0),
        "heel_strikes": [{"period_s": s.period, "step_length_m": s.step_length,
                          **state(s.q_after_strike, s.v_after_strike)} for s in simulation.steps],
        "max_abs_torque": 0.0, "command": command, "versions": versions(),
        "model": model_record(system=walker), "system": system_record(walker),
    }
    metadata["units"] = units_of(metadata, {**IO_UNITS, **UNITS})
    return metadata, trajectory