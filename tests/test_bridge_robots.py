"""Symbolic dynamics of every example-robot-data robot equal Pinocchio's numeric algorithms.

The CasADi functions come from Pinocchio's templates instantiated on SX in our bridge; the
reference is Pinocchio's own compiled double-precision code, called through its Python bindings
(its model of a URDF continuous joint is (cos, sin), spacetime's one angle: the configurations
are mapped, `reference_configuration`).
Each robot is loaded here with a free flyer (the hardest root: quaternions, six unactuated
velocities). A robot that Pinocchio itself cannot load is skipped with Pinocchio's reason, so the
skip list in the report is the list of such robots; those spacetime refuses (an inertia that is
not positive semi-definite) are listed in REFUSED, and those with massless chains (no forward
dynamics exists; Pinocchio's ABA returns NaN) must be reported by `Model.massless_joints`. Tolerance: relative error 1e-9. The two
sides run the same algorithm in a different order of floating-point operations; for the worst-
conditioned mass matrices (fingers of grams under a body of tens of kilograms) rounding reaches
about 1e-11, far below any modelling error.
"""

import numpy as np
import pinocchio as pin
import pytest

import spacetime as st
from spacetime.model import robots

ROBOTS = sorted(robots.available())
# Robots whose files Pinocchio loads but spacetime refuses, and why (checked by the test).
REFUSED = {"romeo_laas_small": "link 'body': the inertia matrix is not positive semi-definite"}
STATES = 3
TOLERANCE = 1e-9


def relative_error(actual, expected) -> float:
    expected = np.asarray(expected, dtype=float)
    actual = np.asarray(actual, dtype=float).reshape(expected.shape)
    return float(np.abs(actual - expected).max() / max(np.abs(expected).max(), 1e-12))


def reference_configuration(model, reference, q):
    """q of Pinocchio's own model: spacetime loads a URDF continuous joint as one angle, Pinocchio
    as an unbounded revolute joint (cos, sin); every other joint's coordinates are the same."""
    out = np.zeros(reference.nq)
    for joint, theirs in zip(model.pinocchio.joints[1:], reference.joints[1:]):
        block = q[joint.idx_q: joint.idx_q + joint.nq]
        if theirs.shortname().startswith("JointModelRUB"):
            block = [np.cos(block[0]), np.sin(block[0])]
        out[theirs.idx_q: theirs.idx_q + theirs.nq] = block
    return out


def pinocchio_loads(name):
    path = robots.urdf_path(name)
    try:
        return pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    except Exception as exc:  # anything Pinocchio raises means Pinocchio cannot load it
        pytest.skip(f"Pinocchio cannot load {name}: {str(exc).strip().splitlines()[0]}")


@pytest.mark.slow
@pytest.mark.parametrize("name", ROBOTS)
def test_symbolic_equals_numeric(name):
    reference = pinocchio_loads(name)
    if name in REFUSED:
        with pytest.raises(st.ModelError, match=REFUSED[name]):
            st.Model.from_robot(name, root="free-flyer")
        return
    model = st.Model.from_robot(name, root="free-flyer")
    continuous = sum(j.shortname().startswith("JointModelRUB") for j in reference.joints)
    assert (model.nq, model.nv) == (reference.nq - continuous, reference.nv)
    data = reference.createData()
    rng = np.random.default_rng(abs(hash(name)) % 2**32)
    frames = [f.name for f in reference.frames]
    picked = sorted({frames[i] for i in np.linspace(1, len(frames) - 1, 4).astype(int)})
    rnea, crba = model.inverse_dynamics, model.mass_matrix
    if model.massless_joints:  # romeo's fingers: no forward dynamics exists, and spacetime says so
        with pytest.raises(st.ModelError, match="no forward dynamics: joints .* move no mass"):
            model.forward_dynamics
        fd = None
    else:
        fd = model.forward_dynamics
    placements = {frame: model.frame_placement(frame) for frame in picked}
    for _ in range(STATES):
        q, v = model.random_state(rng)
        tau, a = rng.uniform(-1, 1, model.nv), rng.uniform(-1, 1, model.nv)
        q_reference = reference_configuration(model, reference, q)
        a_numeric = pin.aba(reference, data, q_reference, v, tau)
        if fd is not None:
            assert np.all(np.isfinite(a_numeric)), "Pinocchio's ABA is NaN where spacetime found no massless joint"
            assert relative_error(fd(q, v, tau), a_numeric) < TOLERANCE
        assert relative_error(rnea(q, v, a), pin.rnea(reference, data, q_reference, v, a)) < TOLERANCE
        M = pin.crba(reference, data, q_reference)
        M = np.triu(M) + np.triu(M, 1).T
        assert relative_error(crba(q), M) < TOLERANCE
        pin.framesForwardKinematics(reference, data, q_reference)
        for frame, placement in placements.items():
            position, rotation = placement(q)
            expected = data.oMf[frames.index(frame)]
            assert relative_error(position, expected.translation) < TOLERANCE
            assert relative_error(rotation, expected.rotation) < TOLERANCE
