"""The `spacetime` command line: solve problem files, simulate the passive walker, see the motions
(report, view), inspect models.

Exit codes: 0 success; 1 the solve or simulation failed (its results folder is still written);
2 bad input (one line `spacetime: error: ...` on stderr, nothing written).
"""

from __future__ import annotations

import argparse
import contextlib
import datetime
import math
import os
import pathlib
import re
import shlex
import sys

from spacetime._lazy import lazy_module
np = lazy_module("numpy")  # `spacetime --help` builds its parser without NumPy

from spacetime import _interrupts as interrupts
from spacetime.errors import SpacetimeError


CHECKPOINT_SUFFIX = ".checkpoint.npz"  # DIR.checkpoint.npz beside the results folder DIR, while solving


class _UsageError(Exception):
    """Bad command-line input, reported as one line with exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # argparse's usage dump, as the one line every error gets
        raise _UsageError(message)


def _solver_option(text: str) -> tuple[str, int | float | str]:
    """KEY=VALUE with VALUE an int, else a float, else a string."""
    key, equals, value = text.partition("=")
    key, value = key.strip(), value.strip()
    if not equals or not key or not value or not key.replace("_", "").isalnum():
        raise _UsageError(f"--solver-option {text!r}: expected KEY=VALUE, for example max_iter=500 or "
                          "mu_strategy=adaptive")
    for convert in (int, float):
        try:
            return key, convert(value)
        except ValueError:
            pass
    return key, value


def _port(text: str) -> int:
    """A TCP port for the viewer's page: 1 to 65535, or 0 for any free one."""
    try:
        port = int(text)
    except ValueError:
        port = None
    if port is None or not 0 <= port <= 65535:
        raise argparse.ArgumentTypeError(f"{text!r} is not a port: give an integer from 1 to 65535 "
                                         "(0: any free port)")
    return port


_ZMQ_URL = re.compile(r"tcp://(?P<host>[A-Za-z0-9.\-]+|\[[0-9A-Fa-f:.]+\]):(?P<port>[0-9]{1,5})|ipc://.+")


def _zmq_url(text: str) -> str:
    """A meshcat server's ZeroMQ address: tcp://HOST:PORT (PORT 1 to 65535) or ipc://PATH."""
    match = _ZMQ_URL.fullmatch(text)
    if match is None or (match["port"] is not None and not 1 <= int(match["port"]) <= 65535):
        raise argparse.ArgumentTypeError(f"{text!r} is not a ZeroMQ address: expected tcp://HOST:PORT (PORT from "
                                         "1 to 65535, for example tcp://127.0.0.1:6000) or ipc://PATH")
    return text


def _finite(text: str) -> float:
    """A finite number (a coordinate of --q or --v)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def _angle(radians: float | None, degrees: float | None) -> float | None:
    return radians if degrees is None else math.radians(degrees)


def _output_folder(out: str | None, name: str) -> pathlib.Path:
    """--out, or a new timestamped folder under results/ in the current directory."""
    if out is not None:
        return pathlib.Path(out)
    stamp = datetime.datetime.now().strftime("%Y%m%d-%H%M%S")
    folder = pathlib.Path("results") / f"{name}-{stamp}"
    suffix = 2
    while folder.exists():
        folder = pathlib.Path("results") / f"{name}-{stamp}-{suffix}"
        suffix += 1
    return folder


def _magnitudes(metadata: dict) -> str:
    pairs = metadata["floquet_multipliers"]
    return " ".join(f"{math.hypot(re, im):.3f}" for re, im in pairs)


def _cycle_line(metadata: dict) -> str:
    cycle = metadata["limit_cycle"]
    if cycle.get("searched") is False:
        return f"passive limit cycle: {cycle['reason']}"
    if not cycle["found"]:
        return f"passive limit cycle: none ({cycle['reason']})"
    verdict = "stable" if metadata["stable"] else "unstable"
    line = (f"passive limit cycle: period {cycle['period_s']:.6f} s, step {cycle['step_length_m']:.6f} m, "
            f"|Floquet multipliers| {_magnitudes(metadata)}: {verdict}")
    if metadata["kind"] == "solve":  # is the passive gait this one? say how far its start is
        line += (f"; its state after heel strike is {cycle['distance_from_initial_state']:.2g} "
                 "(rad, rad/s) from the solved gait's")
    return line


def _solve(args: argparse.Namespace) -> int:
    from spacetime.walking.limit_cycle import PASSIVE_TORQUE
    from spacetime.problem_files.loader import load_problem
    from spacetime.io.folders import check_output_folder
    from spacetime.io.metadata import solution_results
    from spacetime.io.results import write_results
    from spacetime.io.summaries import actuation_summary
    from spacetime.solvers.dispatch import CHECKPOINT_SOLVERS
    from spacetime.solvers.ipopt import DEFAULT_IPOPT
    from spacetime.solvers.multistart import certificate_text

    options = dict(_solver_option(text) for text in args.solver_option)
    loaded = load_problem(args.problem, slope=_angle(args.slope, args.slope_deg), nodes=args.nodes,
                          guess_amplitude=_angle(None, args.guess_amplitude_deg),
                          guess_rate=_angle(None, args.guess_rate_deg_per_s), solver=args.solver,
                          solver_options=options, transcription=args.transcription,
                          parameters=_fixed_parameters(args.set) or None, allow_modules=args.allow_module)
    if loaded.metadata.get("kind") == "multiphase":
        return _solve_multiphase(args, loaded)
    problem = loaded.problem
    if args.resume and args.out is None:
        raise _UsageError("--resume needs --out DIR, the results folder of the interrupted solve")
    out = _output_folder(args.out, problem.name)
    check_output_folder(out, args.overwrite)  # before solving, not after
    checkpoint = out.with_name(out.name + CHECKPOINT_SUFFIX)
    if loaded.metadata["solver"]["name"] not in CHECKPOINT_SOLVERS:  # witkin-kass: nothing to save
        if args.resume:
            raise _UsageError(f"--resume: {loaded.metadata['solver']['name']} keeps no checkpoint; choices: "
                              f"{', '.join(CHECKPOINT_SOLVERS)}")
        checkpoint = None
    if args.resume and not checkpoint.exists():
        raise _UsageError(f"--resume: no checkpoint {checkpoint} to continue from")
    if checkpoint is not None:
        from spacetime.nlp.checkpoint import check_replaceable

        check_replaceable(checkpoint)  # a file of that name that is not a checkpoint is never replaced
    if checkpoint is not None and checkpoint.exists() and not (args.resume or args.overwrite):
        raise _UsageError(f"{checkpoint}: an interrupted solve's checkpoint; continue it with --resume, "
                          "or replace it with --overwrite")
    say = (lambda *_, **__: None) if args.quiet else print
    slope = f", slope {problem.walker.slope:g} rad" if problem.walker is not None else ""
    say(f"spacetime: solving {problem.name} ({loaded.metadata['path']}): "
        f"{problem.transcription.name}, {problem.transcription.nodes} nodes{slope}", flush=True)
    args.checkpoint = (out, checkpoint)  # from here on, Ctrl-C says how to resume (main)
    with _start_executor(args, loaded, say) as executor:
        solution = loaded.solve(progress=not args.quiet, checkpoint=checkpoint,
                                resume_from=checkpoint if args.resume else None, workers=args.workers,
                                certify=not args.all_starts, executor=executor)
    if (solution.success and problem.walker is not None and problem.periodic
            and solution.max_abs_torque < PASSIVE_TORQUE):
        say("spacetime: searching the passive limit cycle from the solved gait's first node", flush=True)
    solver = loaded.metadata["solver"]
    if solver["name"] == "ipopt":
        ipopt = {**DEFAULT_IPOPT, **loaded.ipopt, **solver["options"]}
        ipopt.pop("print_level", None)
    else:
        ipopt = None  # result.json records the other solvers' options under problem_file.solver
    metadata, trajectory = solution_results(solution, problem.system, problem_file=loaded.metadata,
                                            ipopt=ipopt, command=args.command_line, model=problem.model,
                                            periodic=problem.periodic, problem=problem)
    interrupts.check()  # a Ctrl-C that compiled code swallowed on the way: no results folder
    folder = write_results(out, metadata, trajectory, overwrite=args.overwrite)
    if checkpoint is not None:  # the results are whole: nothing left to resume
        checkpoint.unlink(missing_ok=True)
    if args.quiet:
        _write_products(folder, problem.system or problem.model, args.no_report)
        print(folder)
    else:  # the answer first, then the report (its plots and animation take longer than the rest)
        step = f", step length {metadata['step_length_m']:.6f} m" if metadata.get("step_length_m") is not None else ""
        print(f"{problem.name}: {solution.solver} {solution.status} after {solution.iterations} iterations "
              f"({solution.solve_time_s:.2f} s solving, {solution.build_time_s:.2f} s building)")
        impacts = problem.walker is not None and problem.periodic  # the end nodes are heel strikes
        print(f"  {'period' if problem.periodic else 'duration'} {solution.period:.6f} s{step}, "
              f"{actuation_summary(trajectory, solution.dynamics_nodes, impacts)}, "
              f"objective {solution.objective:.6g}, max constraint violation "
              f"{solution.max_constraint_violation:.2g}")
        certified = certificate_text(solution.multistart)
        if certified is not None:
            print(f"  {certified}")
        error = solution.discretisation_error
        if error is not None:
            units = trajectory.column_units
            q_unit, v_unit = (" or ".join(sorted(set(units[name]))) for name in ("q", "v"))
            print(f"  discretisation error (each interval re-integrated): largest {error.max_q:.2g} {q_unit}, "
                  f"{error.max_v:.2g} {v_unit} over {len(error.q)} intervals")
        if not solution.success and solution.violations:
            print(_violated_line(solution))
        if "limit_cycle" in metadata:  # a walker's: searched, or why not (actuated, not periodic, failed)
            print(f"  {_cycle_line(metadata)}")
        print(f"  results: {folder}", flush=True)
        report = _write_products(folder, problem.system or problem.model, args.no_report)
        if report is not None:
            print(f"  report: {report}")
    return 0 if solution.success else 1


def _violated_line(solution) -> str:
    first = solution.violations[0]
    return (f"  violated: {first['module']} at node {first['node']} (value {first['value']:.3g}), "
            f"{len(solution.violations)} listed in result.json")


def _solve_multiphase(args: argparse.Namespace, loaded) -> int:
    """`spacetime solve` of a multiphase file: one IPOPT solve, the stride's Floquet multipliers,
    one results folder."""
    from spacetime.walking.limit_cycle import stride_stability
    from spacetime.io.folders import check_output_folder
    from spacetime.io.metadata import multiphase_results
    from spacetime.io.results import write_results
    from spacetime.io.summaries import force_words
    from spacetime.solvers.ipopt import DEFAULT_IPOPT

    if args.resume:
        raise _UsageError("--resume: a multiphase solve keeps no checkpoint")
    problem = loaded.problem
    out = _output_folder(args.out, problem.name)
    check_output_folder(out, args.overwrite)
    say = (lambda *_, **__: None) if args.quiet else print
    phases = ", ".join(f"{p.name} ({p.problem.transcription.name}, {p.problem.transcription.nodes} nodes)"
                       for p in problem.phases)
    say(f"spacetime: solving {problem.name} ({loaded.metadata['path']}): {len(problem.phases)} phases, "
        f"{phases}{', periodic' if problem.periodic else ''}", flush=True)
    solution = loaded.solve(progress=not args.quiet)
    walkers = loaded.walkers
    walking = any(w is not None for w in walkers)  # without walkers there is no stride to analyse
    if solution.success and problem.periodic and all(w is not None for w in walkers):
        say("spacetime: searching the stride's periodic orbit from the solved gait's first node", flush=True)
    stability = stride_stability(solution, walkers) if walking else False
    ipopt = {**DEFAULT_IPOPT, **loaded.ipopt}
    ipopt.pop("print_level", None)
    metadata, trajectory = multiphase_results(solution, walkers, ipopt=ipopt, command=args.command_line,
                                              problem_file=loaded.metadata, stability=stability, problem=problem)
    interrupts.check()  # a Ctrl-C that compiled code swallowed on the way: no results folder
    folder = write_results(out, metadata, trajectory, overwrite=args.overwrite)
    first = problem.phases[0].problem
    report = _write_products(folder, first.system or first.model, args.no_report)
    if args.quiet:
        print(folder)
        return 0 if solution.success else 1
    print(f"{problem.name}: ipopt {solution.status} after {solution.iterations} iterations "
          f"({solution.solve_time_s:.2f} s solving, {solution.build_time_s:.2f} s building)")
    for record in metadata["phases"]:
        step = f", step length {record['step_length_m']:.6f} m" if record.get("step_length_m") is not None else ""
        rows = [record["rows"][0] + k for k in record["dynamics_nodes"]]  # where Newton's laws hold
        print(f"  phase {record['name']}: duration {record['duration_s']:.6f} s{step}, "
              f"{force_words(trajectory.tau[rows], trajectory.column_units['tau'])}, "
              f"objective {record['objective']:.6g}")
    print(f"  whole motion: {'period' if solution.periodic else 'duration'} {solution.period:.6f} s, objective "
          f"{solution.objective:.6g}, max constraint violation {solution.max_constraint_violation:.2g}")
    if not solution.success and solution.violations:
        print(_violated_line(solution))
    if walking and stability.cycle is None:
        print(f"  periodic stride ({stability.kind}): no Floquet multipliers: {stability.reason}")
    elif walking:
        print(f"  periodic stride ({stability.kind}): period {stability.cycle.period:.6f} s, |Floquet multipliers| "
              f"{_magnitudes(metadata)}: {'stable' if stability.stable else 'unstable'}; its start is "
              f"{stability.distance_from_solution:.2g} (rad, rad/s) from the solved one")
    print(f"  results: {folder}")
    if report is not None:
        print(f"  report: {report}")
    return 0 if solution.success else 1


def _write_products(folder: pathlib.Path, model, no_report: bool) -> pathlib.Path | None:
    """The files made from a results folder: the OpenSim motion, and unless `no_report` the report."""
    from spacetime.io.export import MOTION_FILE, write_opensim_motion
    from spacetime.views.report import write_report
    from spacetime.io.results import load_results
    from spacetime.model.model import Model

    results = load_results(folder)
    if no_report:  # `model`: a Model, or a system (a Walker) with its model
        write_opensim_motion(folder / MOTION_FILE, results.trajectory,
                             model if isinstance(model, Model) else model.model)
        return None
    return write_report(results, model)


def _simulate(args: argparse.Namespace) -> int:
    from spacetime.io.folders import check_output_folder
    from spacetime.io.results import write_results
    from spacetime.walking.results import simulation_results
    from spacetime.walking.simulate import heel_strike_report, simulate
    from spacetime.walking.walker import Walker

    slope = _angle(args.slope, args.slope_deg)
    walker = Walker.compass(**({} if slope is None else {"slope": slope}))
    stance, swing = math.radians(args.stance_deg), math.radians(args.swing_deg)
    stance_rate, swing_rate = math.radians(args.stance_rate_deg_per_s), math.radians(args.swing_rate_deg_per_s)
    q0 = np.array([stance, swing - stance])
    v0 = np.array([stance_rate, swing_rate - stance_rate])
    out = _output_folder(args.out, args.walker)
    check_output_folder(out, args.overwrite)
    simulation = simulate(walker, q0, v0, args.steps)
    if not args.quiet:
        print(heel_strike_report(simulation), flush=True)
        if simulation.steps:
            print("spacetime: searching the limit cycle from the last heel strike", flush=True)
    metadata, trajectory = simulation_results(simulation, walker, steps=args.steps, command=args.command_line)
    interrupts.check()  # a Ctrl-C that compiled code swallowed on the way: no results folder
    folder = write_results(out, metadata, trajectory, overwrite=args.overwrite)
    report = _write_products(folder, walker, args.no_report)
    if args.quiet:
        print(folder)
    else:
        print(_cycle_line(metadata))
        print(f"results: {folder}")
        if report is not None:
            print(f"report: {report}")
    return 0 if metadata["success"] else 1


def _report(args: argparse.Namespace) -> int:
    from spacetime.views.report import write_report
    from spacetime.io.results import load_results
    from spacetime.views.live import open_in_browser

    path = write_report(load_results(args.results), steps=args.steps, grf=args.grf)
    print(path)
    if args.open and not open_in_browser(path.resolve().as_uri()):
        print(f"spacetime: no web browser found; open {path} in one", file=sys.stderr)
    return 0


def _view(args: argparse.Namespace) -> int:
    import time

    from spacetime.io.results import load_results
    from spacetime.views.live import live_view, open_in_browser

    results = load_results(args.results)
    live = live_view(results, zmq_url=args.zmq_url, port=args.port, steps=args.steps)
    try:
        print(f"spacetime: meshcat viewer at {live.url}", flush=True)
        if live.server is not None and args.port != 0 and f":{args.port}/" not in live.url:
            print(f"spacetime: port {args.port} was in use; serving on the next free one", flush=True)
        if not args.no_browser and not open_in_browser(live.url):
            print(f"spacetime: no web browser found; open {live.url} in one", file=sys.stderr, flush=True)
        if live.server is None:
            return 0  # attached: the scene stays on that server
        print("spacetime: serving until Ctrl+C", flush=True)
        while live.server.poll() is None:
            time.sleep(0.5)
        print(f"spacetime: the meshcat server stopped (exit code {live.server.returncode})", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # how the viewer is meant to end
        interrupts.acted_on()
        return 0
    finally:
        live.close()


def _demo(args: argparse.Namespace) -> int:
    from spacetime.model.generators.compass_walker import compass_walker_urdf
    from spacetime.model.model import Model

    model = Model.from_urdf(args.urdf or compass_walker_urdf(), root=args.root)
    units = model.units()
    q = np.array(args.q, dtype=float) if args.q else model.neutral()
    v = np.array(args.v, dtype=float) if args.v else np.zeros(model.nv)
    if q.shape != (model.nq,) or v.shape != (model.nv,):
        raise SpacetimeError(f"--q needs {model.nq} values ({_units_words(units['q'], 'deg')}) and --v {model.nv} "
                             f"({_units_words(units['v'], 'deg/s')})")
    if args.q:  # degrees for angles, metres for translations, as given for the rest (a quaternion)
        q = np.where(np.array(units["q"]) == "rad", np.radians(q), q)
    if args.v:
        v = np.where(np.array(units["v"]) == "rad/s", np.radians(v), v)
    np.set_printoptions(precision=6, suppress=True)
    print(f"{model}\njoints: {', '.join(model.joint_names)}\ngravity: {model.gravity} m/s^2")
    print(f"q = {q} ({_units_words(units['q'])})\nv = {v} ({_units_words(units['v'])})")
    print(f"mass matrix M(q) =\n{np.array(model.mass_matrix(q))}")
    print(f"nonlinear effects h(q, v) = {np.array(model.nonlinear_effects(q, v)).ravel()} "
          f"({_units_words(units['tau'])})")
    print(f"passive acceleration ABA(q, v, 0) = "
          f"{np.array(model.forward_dynamics(q, v, np.zeros(model.nv))).ravel()} ({_units_words(units['a'])})")
    print(f"kinetic + potential energy = {float(model.kinetic_energy(q, v)):.6f} + "
          f"{float(model.potential_energy(q)):.6f} J")
    return 0


def _units_words(units: list[str], angle: str | None = None) -> str:
    """'rad' when every entry has that unit, else each entry's in order ('m, m, rad'); `angle`:
    the unit angles are given in on the command line (deg), in place of rad."""
    shown = [angle if angle and unit.startswith("rad") else unit for unit in units]
    return shown[0] if len(set(shown)) == 1 else ", ".join(shown)


def _robots(args: argparse.Namespace) -> int:
    from spacetime.model import robots

    for name, path in robots.available().items():
        print(f"{name:40s} {path}")
    return 0


def _sweep(args: argparse.Namespace) -> int:
    from spacetime.studies.sweep import parse_parameter, resume, sweep

    if (args.problem is None) == (args.resume is None):
        raise _UsageError("sweep: give a PROBLEM with --param NAME=VALUES, or --resume FOLDER")
    options = {"engine": _engine(args), "chains": args.chains, "stability": not args.no_stability,
               "progress": not args.quiet, "command": args.command_line}
    if args.resume is not None:
        if args.param or args.set or args.out:
            raise _UsageError("sweep --resume FOLDER takes the sweep from FOLDER/sweep.json: no PROBLEM, "
                              "--param, --set or --out")
        result = resume(args.resume, **options)
    else:
        if not args.param:
            raise _UsageError("sweep: no --param NAME=VALUES (for example --param slope=0.01:0.06:26)")
        parameters = dict(parse_parameter(text) for text in args.param)
        fixed = _fixed_parameters(args.set)
        out = _output_folder(args.out, f"sweep-{pathlib.Path(args.problem).stem}")
        result = sweep(args.problem, parameters, out, fixed=fixed, **options)
    failed = sum(1 for row in result.rows if not row["success"])
    if args.quiet:
        print(result.folder)
    else:
        print(f"spacetime: {result.finished} of {result.total} items finished, {failed} failed; "
              f"table {result.table}")
    if result.interrupted:
        return 130
    return 0 if failed == 0 and result.finished == result.total else 1


def _fixed_parameters(texts: list[str]) -> dict[str, float]:
    """--set NAME=VALUE options, one value each."""
    from spacetime.studies.sweep import parse_parameter

    fixed = {}
    for text in texts:
        name, values = parse_parameter(text)
        if len(values) != 1:
            raise _UsageError(f"--set {text!r}: one value, for example --set nodes=40")
        fixed[name] = values[0]
    return fixed


@contextlib.contextmanager
def _start_executor(args: argparse.Namespace, loaded, say):
    """The executor of `solve --scheduler`: the Dask cluster's, for the multistart's starts; None
    without --scheduler. A file without a multistart solves here, and says so."""
    if args.scheduler is None:
        yield None
        return
    if not loaded.metadata["solver"]["multistart"]:
        say(f"spacetime: --scheduler: {loaded.problem.name} is one solve, not a multistart; it runs here",
            flush=True)
        yield None
        return
    from spacetime.studies.engine import Engine

    engine = Engine(scheduler=args.scheduler, connect_timeout=args.connect_timeout, tls_ca_file=args.tls_ca_file,
                    tls_cert=args.tls_cert, tls_key=args.tls_key)
    with engine.connect() as runner:
        say(f"spacetime: the starts run on {engine.description} ({runner.workers} workers)", flush=True)
        yield runner.client.get_executor()


def _engine(args: argparse.Namespace):
    from spacetime.studies.engine import Engine

    return Engine(scheduler=args.scheduler, workers=args.workers, connect_timeout=args.connect_timeout,
                  tls_ca_file=args.tls_ca_file, tls_cert=args.tls_cert, tls_key=args.tls_key, serial=args.serial)


def _engine_options(command: argparse.ArgumentParser) -> None:
    """Where the solves run: a local Dask cluster (default), a scheduler, or this process."""
    where = command.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, help="local Dask worker processes (default: one per core, "
                       "at most 4), listening on 127.0.0.1 only")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run on an existing Dask cluster "
                       "(tcp://HOST:PORT or tls://HOST:PORT); its workers must import spacetime and "
                       "share the output folder's file system")
    where.add_argument("--serial", action="store_true", help="solve in this process, without Dask")
    _remote_options(command)


def _remote_options(command: argparse.ArgumentParser) -> None:
    """How to reach a --scheduler: the wait and the TLS files."""
    from spacetime.studies.engine import DEFAULT_CONNECT_TIMEOUT

    command.add_argument("--connect-timeout", type=float, default=DEFAULT_CONNECT_TIMEOUT, metavar="S",
                         help=f"seconds to wait for --scheduler (default {DEFAULT_CONNECT_TIMEOUT:g})")
    command.add_argument("--tls-ca-file", help="TLS: the CA certificate of a tls:// scheduler")
    command.add_argument("--tls-cert", help="TLS: this client's certificate")
    command.add_argument("--tls-key", help="TLS: this client's private key")


def _bifurcation(args: argparse.Namespace) -> int:
    from spacetime.studies.bifurcation import bifurcation_diagram
    from spacetime.studies.sweep import parse_values

    slopes = [math.radians(value) for value in parse_values(args.slopes_deg, "--slopes-deg")]
    if args.transient < 1 or args.recorded < 2:
        raise _UsageError("bifurcation: --transient must be >= 1 and --recorded >= 2 steps")
    out = _output_folder(args.out, "bifurcation")
    found = bifurcation_diagram(slopes, out, optimizer_nodes=None if args.no_optimizer else args.nodes,
                                engine=_engine(args), transient=args.transient, recorded=args.recorded,
                                progress=not args.quiet)
    if args.quiet:
        print(out)
    else:
        doubling = found["doubling"]
        where = (f"{math.degrees(doubling.slope):.4f} deg" if doubling is not None
                 else "not within the slopes swept")
        print(f"spacetime: period doubling (Floquet multiplier -1) at {where}; "
              f"diagram {out / 'bifurcation.png'}, table {out / 'bifurcation.csv'}")
    return 0


def _bifurcation_parser(commands) -> None:
    command = commands.add_parser("bifurcation", help="the passive compass walker's bifurcation diagram against "
                                  "slope (simulator and optimizer), PNG and CSV")
    command.add_argument("--slopes-deg", default="2:5.3:34", metavar="START:STOP:COUNT",
                         help="slopes in degrees, a range or a list (default 2:5.3:34, every 0.1 deg)")
    command.add_argument("--nodes", type=int, default=40, help="nodes of the optimizer's problem (default 40)")
    command.add_argument("--no-optimizer", action="store_true", help="the simulator only")
    command.add_argument("--transient", type=int, default=300, help="steps walked before recording (default 300)")
    command.add_argument("--recorded", type=int, default=32, help="steps recorded per slope (default 32)")
    command.add_argument("--out", help="folder (default: results/bifurcation-TIMESTAMP)")
    _engine_options(command)
    command.add_argument("--quiet", action="store_true", help="no progress; print only the folder")
    command.set_defaults(run=_bifurcation)


def _search(args: argparse.Namespace) -> int:
    from spacetime.studies.search import DESIGNS, search_optima

    if args.starts < 1:
        raise _UsageError(f"search: --starts must be at least 1, got {args.starts}")
    if args.design not in DESIGNS:
        raise _UsageError(f"search: unknown --design '{args.design}'; choices: {', '.join(DESIGNS)}")
    if not (math.isfinite(args.perturbation_deg) and 0 <= args.perturbation_deg <= 180):
        raise _UsageError(f"search: --perturbation-deg must be from 0 to 180 deg, got {args.perturbation_deg:g}")
    fixed = _fixed_parameters(args.set)
    out = _output_folder(args.out, f"search-{pathlib.Path(args.problem).stem}")
    result = search_optima(args.problem, args.starts, out, seed=args.seed, design=args.design,
                           perturbation=math.radians(args.perturbation_deg), parameters=fixed,
                           engine=_engine(args), stability=not args.no_stability, progress=not args.quiet,
                           command=args.command_line)
    if args.quiet:
        print(result.folder)
    return 0 if result.optima else 1


def _search_parser(commands) -> None:
    command = commands.add_parser("search", help="solve a problem from many initial guesses and list its distinct "
                                  "local optima with their stability (optima.csv, starts.csv, best/)")
    command.add_argument("problem", help="a problem name (as in `spacetime problems`) or a .toml file")
    command.add_argument("--starts", type=int, default=20, help="number of initial guesses (default 20)")
    command.add_argument("--seed", type=int, default=0, help="seed of the random starts (default 0; recorded)")
    command.add_argument("--design", default="random", help="random (default) or grid: starts on an even grid "
                         "of amplitude scales and durations; perturbed: the file's guess, only perturbed")
    command.add_argument("--perturbation-deg", type=float, default=0.0, metavar="SIGMA",
                         help="add N(0, SIGMA) degrees to every joint angle of each start's guess at every node, "
                         "drawn from --seed (default 0: none)")
    command.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                         help="a problem parameter for every start, for example --set nodes=40")
    command.add_argument("--out", help="folder (default: results/search-NAME-TIMESTAMP); must be new or empty")
    _engine_options(command)
    command.add_argument("--no-stability", action="store_true", help="skip the Floquet multipliers")
    command.add_argument("--quiet", action="store_true", help="no progress; print only the folder")
    command.set_defaults(run=_search)


def _sweep_parser(commands) -> None:
    sweeping = commands.add_parser("sweep", help="solve a problem over a grid of parameter values "
                                   "(continuation, on a Dask cluster), one table plus a results folder each")
    sweeping.add_argument("problem", nargs="?", help="a problem name (as in `spacetime problems`) or a .toml file")
    sweeping.add_argument("--param", action="append", default=[], metavar="NAME=VALUES",
                          help="a parameter to sweep, START:STOP:COUNT or A,B,C (SI; NAME_deg for degrees); "
                               "repeatable: the grid is the product. Names: spacetime.problem_files.loader."
                               "problem_parameters, e.g. slope, nodes, duration.upper, joint_range[hip_joint].upper")
    sweeping.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                          help="a parameter fixed for every item (repeatable), e.g. nodes=40")
    sweeping.add_argument("--out", help="sweep folder (default: results/sweep-NAME-TIMESTAMP); the same sweep "
                          "run again into it skips the finished items")
    sweeping.add_argument("--resume", metavar="FOLDER", help="finish the sweep recorded in FOLDER/sweep.json")
    _engine_options(sweeping)
    sweeping.add_argument("--chains", type=int, help="continuation chains (default: one per worker)")
    sweeping.add_argument("--no-stability", action="store_true", help="skip the passive limit cycle and "
                          "Floquet multipliers of each solved gait")
    sweeping.add_argument("--quiet", action="store_true", help="no progress; print only the sweep folder")
    sweeping.set_defaults(run=_sweep)


def _slope_options(command: argparse.ArgumentParser, default: str) -> None:
    slope = command.add_mutually_exclusive_group()
    slope.add_argument("--slope", type=float, help=f"slope angle in rad, > 0 downhill (default: {default})")
    slope.add_argument("--slope-deg", type=float, help="slope angle in degrees")


def build_parser() -> argparse.ArgumentParser:
    from spacetime._seed import (SEED_STANCE_DEG, SEED_STANCE_RATE_DEG_PER_S, SEED_STEPS, SEED_SWING_DEG,
                        SEED_SWING_RATE_DEG_PER_S)

    parser = _Parser(prog="spacetime", description=__doc__,
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    commands = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    solving = commands.add_parser("solve", help="solve a problem file and write a results folder")
    solving.add_argument("problem", help="a problem name (as in `spacetime problems`) or the path of a .toml file")
    solving.add_argument("--out", help="results folder to create (default: results/NAME-TIMESTAMP)")
    _slope_options(solving, "the problem file's")
    solving.add_argument("--transcription", help="the transcription, replacing the file's: finite-differences, "
                         "trapezoidal, hermite-simpson, multiple-shooting, b-spline, an installed "
                         "`spacetime.transcriptions` entry point or 'MODULE:Class' (with --allow-module)")
    solving.add_argument("--nodes", type=int, help="number of nodes of the transcription (>= 4)")
    solving.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                         help="a problem parameter (repeatable; SI, or NAME_deg), as `spacetime sweep --set` takes, "
                         "e.g. transcription.control_points=12 with --transcription b_spline")
    solving.add_argument("--guess-amplitude-deg", type=float, help="initial guess: leg angles from -A to +A")
    solving.add_argument("--guess-rate-deg-per-s", type=float, help="initial guess: leg angular speed")
    solving.add_argument("--solver", help="ipopt (default), witkin-kass, sqpmethod or fatrop (default: the file's "
                         "[solver] name)")
    solving.add_argument("--solver-option", action="append", default=[], metavar="KEY=VALUE",
                         help="an option of the solver (repeatable); VALUE is read as an int, a float or a string")
    solving.add_argument("--allow-module", action="append", default=[], metavar="MODULE",
                         help="let the problem file import its 'MODULE:Class' modules from MODULE (or a "
                         "submodule of it), for example --allow-module my_modules (repeatable); without it a "
                         "file uses registered modules and installed `spacetime.problem.modules` entry points only")
    solving.add_argument("--quiet", action="store_true", help="no progress; print only the results folder")
    where = solving.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=1,
                       help="worker processes for the multistart's starts (default 1; the answer is the same "
                            "whatever the number)")
    where.add_argument("--scheduler", metavar="ADDRESS", help="solve the multistart's starts on an existing "
                       "Dask cluster (tcp://HOST:PORT or tls://HOST:PORT), whose workers import spacetime; the "
                       "answer is the serial one")
    _remote_options(solving)
    solving.add_argument("--all-starts", action="store_true",
                         help="run every start of the multistart, even after one reached the objective's lower "
                              "bound (a certified global optimum)")
    solving.add_argument("--overwrite", action="store_true", help="replace an existing results folder")
    solving.add_argument("--resume", action="store_true", help="continue an interrupted solve from its "
                         f"checkpoint (DIR{CHECKPOINT_SUFFIX}, beside --out DIR, kept while solving)")
    solving.add_argument("--no-report", action="store_true", help="write no report.html and plots (the "
                         "results files and trajectory.mot still are)")
    solving.set_defaults(run=_solve)

    problems = commands.add_parser("problems", help="list the problem files that ship with spacetime")
    problems.set_defaults(run=_problems)

    simulating = commands.add_parser("simulate", help="simulate the passive walker, find its limit cycle, "
                                     "write a results folder")
    simulating.add_argument("walker", choices=["passive-walker"], help="what to simulate: the compass walker "
                            "of models/compass_walker.urdf, without torques")
    simulating.add_argument("--steps", type=int, default=SEED_STEPS, help=f"heel strikes to simulate "
                            f"(default {SEED_STEPS})")
    simulating.add_argument("--out", help="results folder to create (default: results/passive-walker-TIMESTAMP)")
    _slope_options(simulating, "0.0525")
    for name, value, unit in (("stance-deg", SEED_STANCE_DEG, "deg"), ("swing-deg", SEED_SWING_DEG, "deg"),
                              ("stance-rate-deg-per-s", SEED_STANCE_RATE_DEG_PER_S, "deg/s"),
                              ("swing-rate-deg-per-s", SEED_SWING_RATE_DEG_PER_S, "deg/s")):
        what = "angle from the slope normal" if unit == "deg" else "angular velocity"
        leg = name.split("-")[0]
        simulating.add_argument(f"--{name}", type=float, default=value,
                                help=f"initial {leg} leg {what}, just after a heel strike "
                                     f"(default {value:g} {unit}, the seed's)")
    simulating.add_argument("--quiet", action="store_true", help="no report; print only the results folder")
    simulating.add_argument("--overwrite", action="store_true", help="replace an existing results folder")
    simulating.add_argument("--no-report", action="store_true", help="write no report.html and plots")
    simulating.set_defaults(run=_simulate)

    reporting = commands.add_parser("report", help="write a results folder's report.html, plots/*.png and "
                                    "trajectory.mot")
    reporting.add_argument("results", help="a results folder (written by solve or simulate)")
    reporting.add_argument("--steps", type=int, help="walker steps to animate (default 4)")
    reporting.add_argument("--grf", help="a reference ground-reaction-force file (OpenSim ExternalLoads .xml, or "
                                         ".mot/.sto) drawn against the smooth contacts' foot forces (default: "
                                         "the one the problem's contact-force tracking read)")
    reporting.add_argument("--open", action="store_true", help="open the report in the web browser")
    reporting.set_defaults(run=_report)

    viewing = commands.add_parser("view", help="play a results folder's motion in a live meshcat viewer")
    viewing.add_argument("results", help="a results folder (written by solve or simulate)")
    viewing.add_argument("--zmq-url", type=_zmq_url, help="attach to the meshcat server listening there (for example "
                         "tcp://127.0.0.1:6000) instead of starting one")
    viewing.add_argument("--port", type=_port, default=7000, help="web port to try first for a new server "
                         "(1 to 65535, default 7000; the next free one is taken; 0: any free port)")
    viewing.add_argument("--steps", type=int, help="walker steps to animate (default 4)")
    viewing.add_argument("--no-browser", action="store_true", help="only print the viewer's address")
    viewing.set_defaults(run=_view)

    demo = commands.add_parser("demo", help="load a model (default: the compass walker) and print its dynamics")
    demo.add_argument("--urdf", help="URDF file (default: the nominal compass walker)")
    demo.add_argument("--root", default="revolute-y", help="how the root link is attached (default revolute-y)")
    demo.add_argument("--q", nargs="+", type=_finite, help="configuration, degrees for angles")
    demo.add_argument("--v", nargs="+", type=_finite, help="velocity, degrees/s for angles")
    demo.set_defaults(run=_demo)
    _sweep_parser(commands)
    _search_parser(commands)
    _bifurcation_parser(commands)
    listing = commands.add_parser("robots", help="list the example-robot-data robots by name")
    listing.set_defaults(run=_robots)
    schema = commands.add_parser("schema", help="write the JSON Schema (draft 2020-12) of problem files, for "
                                 "editors (Taplo, Even Better TOML) and checks")
    schema.add_argument("-o", "--out", metavar="FILE", help="write it to FILE (atomically, replacing it) instead "
                        "of stdout")
    schema.set_defaults(run=_schema)
    return parser


def _schema(args: argparse.Namespace) -> int:
    from spacetime.problem_files.json_schema import schema_text, write_schema

    if args.out is None:
        sys.stdout.write(schema_text())
    else:
        write_schema(args.out)
    return 0


def _problems(args: argparse.Namespace) -> int:
    from spacetime.problem_files.loader import available_problems, problems_folder

    for name in available_problems():
        print(f"{name:30s} {problems_folder() / (name + '.toml')}")
    return 0


def _interrupted(args: argparse.Namespace | None) -> str:
    """What Ctrl-C prints: with a solve's checkpoint on disk, the exact command that resumes it."""
    out, checkpoint = getattr(args, "checkpoint", (None, None))
    if checkpoint is None or not checkpoint.exists():
        return "spacetime: interrupted"
    again = [word for word in args.command_line if word != "--resume"]  # --overwrite kept: DIR may exist
    again += ["--out", str(out)] if args.out is None else []  # the timestamped folder chosen
    resume = " ".join(shlex.quote(word) for word in [*again, "--resume"])
    return f"spacetime: interrupted; the solve's progress is in {checkpoint}; continue it with: {resume}"


def _one_line(message: str) -> str:
    """The message with line breaks it quotes (from an argument, a file name) shown as \\n, so an
    error stays one line."""
    return message.replace("\r", "\\r").replace("\n", "\\n")


def _stdout_gone() -> bool:
    """Whether standard output is a pipe whose reader has closed it: the kernel reports POLLERR on
    the write end of a pipe with no reader (a failed write may leave nothing buffered to flush)."""
    import select

    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & select.POLLERR for _, events in poller.poll(0))
    except (AttributeError, OSError, ValueError):  # no poll (Windows), or no file behind sys.stdout
        try:
            sys.stdout.flush()
        except BrokenPipeError:
            return True
        return False


def _reader_went_away() -> int:
    """Stop quietly, as shell tools do when the reader of their output exits (`| head`): 141, the
    status of a process ended by SIGPIPE, and no traceback, also not when Python flushes at exit."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    return 128 + 13


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    interrupts.imported()  # the console command's start-up is over: Ctrl-C before here exited 130
    interrupts.install()  # Ctrl-C that compiled code caught is raised again (spacetime._interrupts)
    args = None
    try:
        args = build_parser().parse_args(argv)
        args.command_line = ["spacetime", *argv]
        status = args.run(args)
        sys.stdout.flush()  # a reader that went away (`spacetime problems | head -1`) shows here, not at exit
        interrupts.check()
        return status
    except BrokenPipeError:
        if not _stdout_gone():
            raise  # another pipe (a worker's, a socket): a failure of the command, not of its reader
        return _reader_went_away()
    except (KeyboardInterrupt, Exception) as exc:
        # An error raised while a Ctrl-C is pending is that Ctrl-C, turned into another error by
        # compiled code (CasADi's wrappers raise SystemError "returned a result with an exception set")
        if isinstance(exc, KeyboardInterrupt) or interrupts.pending():
            interrupts.acted_on()  # a sweep keeps what finished and says so itself; elsewhere, just stop
            print(_interrupted(args), file=sys.stderr)
            return 130
        if not isinstance(exc, (SpacetimeError, _UsageError)):
            raise
        print(f"spacetime: error: {_one_line(str(exc))}", file=sys.stderr)
        return 2

