"""Force elements: forces on the generalized coordinates from the state, with states and controls
of their own (`ForceElement`, base.py); `Problem(forces=[...])` adds them to Newton's laws and
every built-in transcription integrates their states. Built-ins: `FirstOrderTorque` (a motor
with activation dynamics), `JointSpring` (a passive spring-damper), `Muscles` (an .osim model's
DeGroote-Fregly 2016 muscles)."""

from spacetime.problem.forces.base import ForceElement, force_dynamics
from spacetime.problem.forces.first_order_torque import FirstOrderTorque
from spacetime.problem.forces.joint_spring import JointSpring
from spacetime.problem.forces.muscles import Muscles

__all__ = ["FirstOrderTorque", "ForceElement", "JointSpring", "Muscles", "force_dynamics"]
