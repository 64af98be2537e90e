"""Force elements: forces on the generalized coordinates from the state, with states and controls
of their own (`ForceElement`, base.py); `Problem(forces=[...])` adds them to Newton's laws and
every built-in transcription integrates their states. Built-ins: `CoordinateActuator` (an ideal actuator driven by a control), `FirstOrderTorque` (a motor
with activation dynamics), `JointSpring` (a passive spring-damper), `SmoothContacts` (OpenSim's smooth
sphere-floor contacts), `Muscles` (an .osim model's DeGroote-Fregly 2016 muscles)."""

from spacetime._lazy import lazy_exports

_PUBLIC = {
    "spacetime.problem.forces.base": ("ForceElement", "force_dynamics", "middle"),
    "spacetime.problem.forces.coordinate_actuator": ("CoordinateActuator",),
    "spacetime.problem.forces.first_order_torque": ("FirstOrderTorque",),
    "spacetime.problem.forces.joint_spring": ("JointSpring",),
    "spacetime.problem.forces.smooth_contact": ("SmoothContacts",),
    "spacetime.problem.forces.muscles": ("Muscles",),
    "spacetime.problem.forces.registry": ("FORCES", "register_force"),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _PUBLIC)
