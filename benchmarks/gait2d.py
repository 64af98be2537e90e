"""Moco's example2DWalking (2D_gait.osim) tracking and prediction, solved by spacetime, against Moco.

    python -m benchmarks gait2d                 # spacetime's track and predict; Moco's numbers from its JSON
    python benchmarks/gait2d.py --moco PYTHON   # and Moco's track run first, in the same run, by PYTHON
                                                # (a Python with opensim 4.6: benchmarks/moco/example2d_walking.py)

The problems are those of benchmarks/moco/example2d_walking.py, term by term on Moco's definitions
(`track_problem`, `predict_problem` build them; their docstrings list every setting):

- track: MocoStateTrackingGoal of the 6 Hz filtered coordinates and their derivatives (weight 1),
  MocoControlGoal on all 19 controls (18 excitations and the lumbar actuator's control, exponent 2,
  weight 10, integrated, not divided), MocoContactTrackingGoal of both feet's forces (weight 1,
  divided by m g, the plane normal to z), half-stride mirror periodicity (pelvis_tx's position
  excluded, activations and the lumbar control too), the example's coordinate bounds, speeds
  within +-50, 0.470089 s, Hermite-Simpson on 24 intervals (MocoTrack's 0.02 s mesh);
- predict: effort exponent 3 divided by pelvis_tx's displacement (weight 10), average speed
  1.2 m/s, the same periodicity and bounds, duration free in [0.4, 0.6] s, 50 intervals, started
  from the tracking solution.

Moco's numbers come from OUT/moco-track.json as its script writes it (default: the copy under
benchmarks/moco/), or from a run in the same process tree (--moco). Results go to
benchmarks/measured-gait2d.json. No timing is asserted anywhere.
"""

from __future__ import annotations

import argparse
import json
import math
import pathlib
import subprocess
import sys
import time

import numpy as np

FOLDER = pathlib.Path(__file__).resolve().parent
DEG = math.pi / 180
TRACKED_DURATION = 0.470089  # Moco's example: 0.47008941 s, inside the filtered data (see the Moco script)
# The example's bounds on the coordinates (rad, m)
BOUNDS = {
    "pelvis_tilt": (-20 * DEG, -10 * DEG), "pelvis_tx": (0.0, 1.0), "pelvis_ty": (0.75, 1.25),
    "hip_flexion_l": (-10 * DEG, 60 * DEG), "hip_flexion_r": (-10 * DEG, 60 * DEG),
    "knee_angle_l": (-50 * DEG, 0.0), "knee_angle_r": (-50 * DEG, 0.0),
    "ankle_angle_l": (-15 * DEG, 25 * DEG), "ankle_angle_r": (-15 * DEG, 25 * DEG),
    "lumbar": (0.0, 20 * DEG),
}
SPEED_BOUND = 50.0  # Moco's default bounds on speeds: +-50 (rad/s, m/s)
FEET = {"Right_GRF": ["contactHeel_r", "contactFront_r"], "Left_GRF": ["contactHeel_l", "contactFront_l"]}
LUMBAR = {"joint": "lumbar", "optimal_force": 1.0, "min_control": -150.0, "max_control": 150.0}  # 2D_gait's lumbarAct
MOCO_JSON = FOLDER / "moco" / "moco-track.json"
MEASURED = FOLDER / "measured-gait2d.json"


def data_folder() -> pathlib.Path:
    import spacetime as st

    return st.model.models_folder() / "opensim"


def _common(model, path, intervals: int):
    """The parts both problems share: forces, periodicity and bounds."""
    import spacetime as st
    from spacetime.problem.forces import CoordinateActuator, Muscles, SmoothContacts

    forces = [Muscles("muscles", ignore_tendon_compliance=True), SmoothContacts.from_osim(path),
              CoordinateActuator("lumbarAct", **LUMBAR)]
    constraints = [st.constraints.Periodicity(transition="mirror", exclude=["pelvis_tx"]),
                   st.constraints.StatePeriodicity(mirror=True),
                   st.constraints.ControlPeriodicity(pattern="lumbarAct/control")]
    constraints += [st.constraints.JointRange(joint, low, high) for joint, (low, high) in BOUNDS.items()]
    constraints += [st.constraints.JointVelocityRange(joint, -SPEED_BOUND, SPEED_BOUND) for joint in model.joint_names]
    return forces, constraints, st.transcriptions.HermiteSimpson(intervals + 1, interpolate_controls=True)


def track_problem(intervals: int = 24, duration: float = TRACKED_DURATION):
    """Moco's MocoTrack problem of example2DWalking (see the module docstring), on
    `intervals` Hermite-Simpson intervals: a `spacetime.Problem`."""
    import spacetime as st

    folder = data_folder()
    path = folder / "2D_gait.osim"
    model = st.Model.from_osim(path)
    forces, constraints, transcription = _common(model, path, intervals)
    objectives = [
        st.objectives.StateTracking(file=str(folder / "referenceCoordinates.sto"), lowpass=6.0, speeds="derivative",
                                    allow_unused=True, weight=1.0),
        st.objectives.ControlSquared(weight=10.0),
        st.objectives.ContactForceTracking(file=str(folder / "referenceGRF.xml"), groups=FEET, projection="plane",
                                           projection_vector=[0.0, 0.0, 1.0], weight=1.0),
    ]
    constraints = [st.constraints.Duration(duration, duration)] + constraints
    return st.Problem(model=model, transcription=transcription, actuated=[], forces=forces,
                      constraints=constraints, objectives=objectives, name="gait2d-track")


def predict_problem(intervals: int = 50, speed: float = 1.2, duration: tuple[float, float] = (0.4, 0.6)):
    """Moco's predictive problem of example2DWalking (see the module docstring): a `spacetime.Problem`."""
    import spacetime as st

    folder = data_folder()
    path = folder / "2D_gait.osim"
    model = st.Model.from_osim(path)
    forces, constraints, transcription = _common(model, path, intervals)
    objectives = [st.objectives.ControlSquared(weight=10.0, exponent=3, divide_by_displacement="pelvis_tx")]
    constraints = [st.constraints.Duration(*duration), st.constraints.AverageSpeed(speed)] + constraints
    return st.Problem(model=model, transcription=transcription, actuated=[], forces=forces,
                      constraints=constraints, objectives=objectives, name="gait2d-predict")
