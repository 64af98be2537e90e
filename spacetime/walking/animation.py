"""A walker's animation: consecutive steps of its periodic gait down the slope (`Walker.animate`,
which `spacetime.views` plays through the system protocol): at each heel strike the legs swap
roles through the walker's relabel map, and the new stance foot, at the landing point, stays
pinned until the next strike."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from spacetime.errors import ResultsError, SpacetimeError
from spacetime.io.models import phase_models
from spacetime.limits import check_memory
from spacetime.views.motion import FPS, Motion, frame_times, joint_frames, resample, resample_linear

WALKER_STEPS = 4
PERIODICITY_TOLERANCE = 1e-3  # rad: a step that does not repeat itself to this is shown alone


@dataclass(frozen=True)
class Step:
    """One step of a walk: its rows of the results, its time from its heel strike, its walker,
    step length and the swing foot's height at its end."""

    @property
    def relabel(self) -> np.ndarray:
        """The (pitch, joints) block of the walker's relabel map."""
        return self.walker.relabel[:, 2:]

    rows: slice
    t: np.ndarray  # (rows,) s from the step's start
    walker: object  # spacetime.walking.Walker
    step_length: float  # m
    landing_height: float  # m, of the swing foot at the step's end


def steps_of(results, walker) -> list[Step]:
    """The steps a results folder holds: one, or one per phase of a multiphase walk, each with its
    own walker (`phase_models`)."""
    phases = results.metadata.get("phases") or []
    if not phases:
        parts = [(None, slice(0, len(results.t)), walker)]
    else:
        parts = [(phase["name"], slice(*phase["rows"]), each) for phase, each in zip(phases, phase_models(results))]
    steps = []
    for name, rows, each in parts:
        if not isinstance(each, type(walker)) or each.nq != walker.nq:
            raise ResultsError(f"{results.folder}: phase '{name}' is not a step of a walker like the first "
                               "phase's; a multiphase motion is drawn as a walk only when every phase is")
        length, height = (float(x) for x in np.array(each.swing_foot_position(results.q[rows][-1])).ravel())
        steps.append(Step(rows, results.t[rows] - results.t[rows][0], each, length, height))
    return steps


def walking_motion(results, walker, steps: int | None = None, fps: float = FPS) -> Motion:
    """Consecutive steps of a walker's gait in the floating model of its first stance leg.

    Step k plays the k-th step's trajectory (the one step a single-phase folder holds, or the
    phases of a multiphase walk in turn) relabelled back into the first step's labels: the
    floating pitch and joints are A_0^-1 ... A_(k-1)^-1 q(t), A_j the relabel map's (pitch, joints)
    block of step j (the legs swap at each strike: for a biped A^2 = I), and the floating x, z put
    the step's stance foot (the first stance foot on even steps, the first swing foot on odd ones)
    where the previous steps have brought it down the slope. For the walkers of
    `Walker.compass_pair` this draws each phase with the first walker's legs, which are the same
    physical legs relabelled.
    """
    import pinocchio as pin

    steps = WALKER_STEPS if steps is None else steps
    if steps < 1:
        raise SpacetimeError(f"steps must be at least 1, got {steps}")
    q = results.q
    if q.shape[1] != walker.nq:
        raise ResultsError(f"{results.folder}: q has {q.shape[1]} columns, the walker {walker.model.source} "
                           f"has nq = {walker.nq}")
    cycle = steps_of(results, walker)
    back = [np.linalg.inv(step.relabel) for step in cycle]  # each step's labels -> the previous step's
    mismatch = max(float(np.abs(step.relabel @ q[step.rows][-1] - q[cycle[(j + 1) % len(cycle)].rows][0]).max())
                   for j, step in enumerate(cycle))
    landing = max(abs(step.landing_height) for step in cycle)
    note, identity = "", np.eye(len(back[0]))
    # One floating model draws every step, its stance foot pinned on even steps and its swing foot
    # on odd ones: so any two consecutive steps must swap the legs back.
    swap_back = all(np.allclose(back[j] @ back[(j + 1) % len(back)], identity, atol=1e-12) for j in range(len(back)))
    if steps > 1 and not swap_back:
        note = "one step shown: the relabel maps do not swap the legs back after two steps"
        cycle = cycle[:1]
    elif steps > len(cycle) and (mismatch > PERIODICITY_TOLERANCE or landing > PERIODICITY_TOLERANCE):
        note = (f"{'one step' if len(cycle) == 1 else 'the phases once'} shown: the motion does not repeat itself "
                f"(a heel strike's configuration is {mismatch:.2g} rad from the next step's first node, a swing "
                f"foot lands {landing:.2g} m above the slope)")
    if note:
        steps = len(cycle)
    played = [cycle[k % len(cycle)] for k in range(steps)]
    starts = np.concatenate([[0.0], np.cumsum([step.t[-1] for step in played])])
    # Each frame holds the floating configuration and every joint's position and axis, and the
    # report writes them as text (about 20 bytes a number, several copies on the way).
    frames = float(starts[-1]) * fps + 1
    check_memory("animation", f"{steps} steps ({frames:.0f} frames at {fps:g} frames/s)",
                 frames * (walker.floating.nq + 7 * results.tau.shape[1]) * 8 * 50)
    times = frame_times(float(starts[-1]), fps)
    k = np.minimum(np.searchsorted(starts, times, side="right") - 1, steps - 1)
    floating = walker.floating
    data = floating.pinocchio.createData()
    feet = [floating.frame_id(walker.stance_foot), floating.frame_id(walker.swing_foot)]
    to_first, advance = [identity], np.concatenate([[0.0], np.cumsum([step.step_length for step in played])])
    for j in range(1, steps):
        to_first.append(to_first[-1] @ back[(j - 1) % len(cycle)])
    configurations = np.zeros((len(times), floating.nq))
    stance_q = np.zeros((len(times), walker.nq))
    tau = np.zeros((len(times), results.tau.shape[1]))
    positions = np.zeros((len(times), results.tau.shape[1], 3))
    axes = np.zeros_like(positions)
    for j, step in enumerate(played):
        here = k == j
        local = times[here] - starts[j]
        stance_q[here] = resample(step.walker.model.pinocchio, step.t, q[step.rows], local)
        tau[here] = resample_linear(step.t, results.tau[step.rows], local)
        offset = np.tile([advance[j], 0.0, 0.0], (int(here.sum()), 1))  # the step's stance foot, on the slope
        positions[here], axes[here] = joint_frames(step.walker.model, results, stance_q[here], offset)
    for i, (j, qs) in enumerate(zip(k, stance_q)):
        joints = to_first[j] @ qs
        configuration = np.r_[0.0, 0.0, joints]
        pin.framesForwardKinematics(floating.pinocchio, data, configuration)
        foot = data.oMf[feet[j % 2]].translation
        configurations[i] = np.r_[advance[j] - foot[0], -foot[2], joints]
    return Motion(times, configurations, floating.pinocchio, positions, axes, tau, steps,
                  float(advance[-1] / steps), walker.slope, note)
