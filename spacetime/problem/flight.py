"""The invariants of a flight phase: what the continuous dynamics keep exactly.

With no contact, gravity is the only external force: the whole body's centre of mass follows the
ballistic parabola c(t) = c0 + c'0 t + g t^2 / 2 and the angular momentum about it is constant.
A transcription imposes Newton's laws only at its nodes (the floating base's rows of the torque
are zero there, so c'' = g and L' = 0 at every node), and an optimizer can move the joints so
violently between the nodes that the transcription's error there lends the body momentum it
cannot have (a longer flight for a cheaper take-off). The constraints `ballistic_center_of_mass`
and `conserved_angular_momentum` (spacetime.constraints) impose the invariants themselves at every
node, in closed form from the phase's first node, which removes that loophole without biasing the
answer: every motion of the continuous dynamics satisfies them. This file holds what they compute.

`centroidal_angular_momentum(model)`: (q, v) -> the angular momentum about the centre of mass
(world axes), written from each joint's body (Pinocchio's per-joint inertias, their placements
and velocities), checked against `pinocchio.computeCentroidalMomentum` in the tests.
"""

from __future__ import annotations

import casadi
import numpy as np
import pinocchio as pin

from spacetime.errors import ProblemError


def centroidal_angular_momentum(model) -> casadi.Function:
    """(q, v) -> L (3,), kg m^2/s: the whole body's angular momentum about its centre of mass,
    in world axes: the sum over bodies of R I R^T w + m (c_i - c) x c_i'."""
    q, v = casadi.SX.sym("q", model.nq), casadi.SX.sym("v", model.nv)
    com, com_velocity = model.center_of_mass(q, v)
    total = casadi.SX.zeros(3)
    pinocchio_model = model.pinocchio
    for joint in range(1, pinocchio_model.njoints):
        inertia = pinocchio_model.inertias[joint]
        if inertia.mass <= 0 and np.abs(inertia.inertia).max() <= 0:
            continue
        name = pinocchio_model.names[joint]
        position, rotation = model.frame_placement(name)(q)
        linear, angular = model.frame_velocity(name)(q, v)  # world axes, at the joint's origin
        lever = rotation @ casadi.DM(inertia.lever)
        centre_velocity = linear + casadi.cross(angular, lever)
        spin = rotation @ casadi.DM(inertia.inertia) @ rotation.T @ angular
        total += spin + inertia.mass * casadi.cross(position + lever - com, centre_velocity)
    return casadi.Function("centroidal_angular_momentum", [q, v], [total], ["q", "v"], ["L"])


def moving_rows(function: casadi.Function, model, label: str) -> list[int]:
    """The rows of function(q, v) that are not identically zero (a planar model's momentum about x
    and z, its centre of mass along y): constraining 0 = 0 would make the Jacobian rank-deficient."""
    rng = np.random.default_rng(3)
    samples = [np.abs(np.array(function(*model.random_state(rng))).ravel()) for _ in range(4)]
    rows = [i for i in range(function.size1_out(0)) if max(s[i] for s in samples) > 1e-12]
    if not rows:
        raise ProblemError(f"{label}: {model.source} has no moving rows (no floating base?)")
    return rows


def check_flight(problem, label: str) -> None:
    """ProblemError if the problem's phase has contacts: a flight invariant holds only without them."""
    if getattr(problem, "contacts", None):
        raise ProblemError(f"{problem.name}: {label} holds only in flight, and this phase has contacts "
                           f"({', '.join(c.frame for c in problem.contacts)})")


def pinocchio_flight_invariants(model, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Numeric centre of mass, its velocity and the angular momentum about it (Pinocchio's own
    algorithms) at each row of q (n, nq) and v (n, nv): for checking a solved flight."""
    data = model.pinocchio.createData()
    com, velocity, momentum = [], [], []
    for qk, vk in zip(q, v):
        pin.centerOfMass(model.pinocchio, data, qk, vk)
        com.append(data.com[0].copy())
        velocity.append(data.vcom[0].copy())
        momentum.append(pin.computeCentroidalMomentum(model.pinocchio, data, qk, vk).angular.copy())
    return np.array(com), np.array(velocity), np.array(momentum)
