"""Force elements: forces on the generalized coordinates from the state, with states and controls
of their own (`ForceElement`, base.py); `Problem(forces=[...])` adds them to Newton's laws and
every built-in transcription integrates their states. Built-ins: `FirstOrderTorque` (a motor
with activation dynamics), `JointSpring` (a passive spring-damper)."""

from spacetime.problem.forces.base import ForceElement, force_dynamics
from spacetime.problem.forces.first_order_torque import FirstOrderTorque
from spacetime.problem.forces.joint_spring import JointSpring

__all__ = ["FirstOrderTorque", "ForceElement", "JointSpring", "force_dynamics"]
