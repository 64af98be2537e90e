"""Model functions evaluated numerically by Pinocchio, with Pinocchio's analytical derivatives.

The bridge's functions are Pinocchio's algorithms traced on casadi.SX: CasADi differentiates the
trace, and at humanoid size that trace's Jacobian is millions of operations. The functions here
are `casadi.Callback`s with the same inputs and outputs as the bridge's: their values come from
Pinocchio's numeric algorithms (rnea, aba, forward kinematics, centerOfMass) and their Jacobians
from its analytical derivatives (computeRNEADerivatives, computeABADerivatives,
getFrameVelocityDerivatives, getFrameAccelerationDerivatives, frame and center-of-mass
Jacobians), exact to rounding, with no finite differences and nothing traced.

Two backends (`BACKENDS`, `DEFAULT_BACKEND`):
- "external" (the default where the compiled bridge has it): inverse and forward dynamics are
  CasADi external functions compiled into the bridge (bridge/external.cpp), which CasADi calls
  from C with no Python in the loop (a map over nodes, the NLP's Jacobian and Hessian assembly).
  They carry their Jacobian, forward and reverse sweeps, and the exact Hessian of lambda^T f:
  Pinocchio's computeRNEASecondOrderDerivatives for inverse dynamics and, by differentiating
  rnea(q, v, aba(q, v, tau)) = tau twice, the same tensors for forward dynamics. Pinocchio has
  no second derivatives of frame velocities and accelerations, so the frame functions and the
  centre of mass are the bridge's traced SX functions on this backend, of the quaternions
  normalised (the convention below; a frame's kinematics is a chain of a few joints: small
  traces, exact second derivatives from CasADi, evaluated in C).
  An NLP on this backend therefore has an exact Hessian; it is never compiled to C (the generated
  code would call symbols of the bridge), see `holds_externals`.
- "callback": the Python `casadi.Callback`s below, first derivatives only, for every function of
  ANALYTICAL_FUNCTIONS; what a bridge without the external functions gives.

What the callbacks do not have:
- second derivatives: a callback's Jacobian has no Jacobian of its own, so an NLP that holds one
  is solved with a quasi-Newton Hessian (IPOPT's limited-memory; `spacetime.solvers.dispatch`);
- C code: an NLP that holds one is never compiled;
- CasADi's deserialization (a callback serializes as its name, which holds a hash of its recipe:
  enough for an NLP's fingerprint, `spacetime.nlp.nlp.NLP.fingerprint`): they pickle as their
  recipe (the model's archive, the function's name, frame and reference) and are rebuilt on
  unpickling (`AnalyticalCheckedFunction.__reduce__`).
- SX: a callback takes casadi.MX (or numbers) only, so a problem on this path must build with MX
  (`spacetime.problem.problem.Problem.symbols`).

Off the unit sphere (a free-flyer's or a spherical joint's quaternion that is not unit norm) the
bridge's traced functions and these differ: the traced rotation matrix is Eigen's formula of the
raw quaternion, while these read the quaternion as normalised. Their values agree on unit
quaternions and their Jacobians agree along every direction that keeps the norm (the tangent
space); along the quaternion itself these Jacobians are zero. The transcriptions that take a
quaternion constrain it to unit norm at every node, so both paths have the same solutions.
"""

from __future__ import annotations

import hashlib
import threading
from dataclasses import dataclass

import casadi
import numpy as np
import pinocchio as pin

from spacetime.errors import ModelError
from spacetime.model.symbolic import (EXTERNAL_PREFIX, CheckedFunction, build_function, external_function,
                                      has_external_functions)

# The functions this module provides; the model's others stay on the bridge's traced path.
ANALYTICAL_FUNCTIONS = ("inverse_dynamics", "forward_dynamics", "frame_placement", "frame_velocity",
                        "frame_acceleration", "center_of_mass")

_REFERENCES = {"world": pin.ReferenceFrame.WORLD, "local": pin.ReferenceFrame.LOCAL,
               "local_world_aligned": pin.ReferenceFrame.LOCAL_WORLD_ALIGNED}


# The functions the bridge evaluates as external functions (bridge/external.cpp).
EXTERNAL_FUNCTIONS = ("inverse_dynamics", "forward_dynamics")
BACKENDS = ("external", "callback")
# "external" where the compiled bridge has the external functions (a bridge built before them
# has not: then the callbacks). A process may set it before building models (the benchmarks do).
DEFAULT_BACKEND = "external" if has_external_functions() else "callback"


@dataclass(frozen=True)
class Recipe:
    """What an analytical function is a function of: a Pinocchio model (its text archive) and the
    function's name, frame index (-1: none) and reference frame; enough to build it again.
    `backend`: one of BACKENDS, "" for DEFAULT_BACKEND at the time the function is built."""

    archive: str
    name: str
    frame_id: int = -1
    reference: str = "local_world_aligned"
    label: str = ""
    source: str = ""
    backend: str = ""

    @property
    def digest(self) -> str:
        """A short hash of the recipe: part of the function's CasADi name, so that an NLP's
        fingerprint (in whose serialization a callback is its name) tells two models apart."""
        text = "\n".join((self.name, str(self.frame_id), self.reference, self.archive))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _signature(recipe: Recipe, nq: int, nv: int) -> tuple[list[tuple[str, int, int]], list[tuple[str, int, int]]]:
    """(inputs, outputs) as (name, rows, columns): those of the bridge's function of that name."""
    name = recipe.name
    if name == "inverse_dynamics":
        return [("q", nq, 1), ("v", nv, 1), ("a", nv, 1)], [("tau", nv, 1)]
    if name == "forward_dynamics":
        return [("q", nq, 1), ("v", nv, 1), ("tau", nv, 1)], [("a", nv, 1)]
    if name == "frame_placement":
        return [("q", nq, 1)], [("position", 3, 1), ("rotation", 3, 3)]
    if name == "frame_velocity":
        return [("q", nq, 1), ("v", nv, 1)], [("linear", 3, 1), ("angular", 3, 1)]
    if name == "frame_acceleration":
        return [("q", nq, 1), ("v", nv, 1), ("a", nv, 1)], [("linear", 3, 1), ("angular", 3, 1)]
    if name == "center_of_mass":
        return [("q", nq, 1), ("v", nv, 1)], [("position", 3, 1), ("velocity", 3, 1)]
    raise ModelError(f"no analytical '{name}'; the analytical path has {', '.join(ANALYTICAL_FUNCTIONS)}")


def _skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _skew_columns(columns: np.ndarray) -> np.ndarray:
    """skew(c) for each column c of a 3 x n array: (n, 3, 3)."""
    n = columns.shape[1]
    out = np.zeros((n, 3, 3))
    out[:, 0, 1], out[:, 0, 2] = -columns[2], columns[1]
    out[:, 1, 0], out[:, 1, 2] = columns[2], -columns[0]
    out[:, 2, 0], out[:, 2, 1] = -columns[1], columns[0]
    return out


class _Evaluator:
    """One model's numeric values and Jacobians (Jacobians with respect to q in q's own
    coordinates: Pinocchio's tangent-space derivatives times the left inverse of the tangent map)."""

    def __init__(self, recipe: Recipe):
        model = pin.Model()
        model.loadFromString(recipe.archive)
        self.model, self.data = model, model.createData()
        self.recipe = recipe
        self.frame_id = recipe.frame_id
        self.reference = _REFERENCES[recipe.reference]
        self.nq, self.nv = model.nq, model.nv
        # CasADi may call a function from several threads (a parallel map): one Data each would
        # do, one lock is simpler and the maps here are serial.
        self.lock = threading.Lock()
        # The joints whose q is not their velocity's integral (nq != nv): a quaternion (free-flyer,
        # spherical joint) has its tangent map in closed form, any other such joint the traced one
        self.quaternion_joints, self.tangent = [], None
        for joint in model.joints[1:]:
            if joint.nq == joint.nv:
                continue
            kind = joint.shortname()
            if kind == "JointModelFreeFlyer":
                self.quaternion_joints.append((joint.idx_q, joint.idx_v, True))
            elif kind == "JointModelSpherical":
                self.quaternion_joints.append((joint.idx_q, joint.idx_v, False))
            else:
                self.tangent = self._traced_tangent()
                self.quaternion_joints = []
                break
        self.on_group = model.nq != model.nv
        # the joints with q' = v, as runs (q start, v start, length) of consecutive entries
        self.plain_runs: list[list[int]] = []
        for joint in model.joints[1:]:
            if joint.nq != joint.nv or joint.nv == 0:
                continue
            last = self.plain_runs[-1] if self.plain_runs else None
            if last is not None and last[0] + last[2] == joint.idx_q and last[1] + last[2] == joint.idx_v:
                last[2] += joint.nv
            else:
                self.plain_runs.append([joint.idx_q, joint.idx_v, joint.nv])
        self.upper = np.triu(np.ones((model.nv, model.nv), dtype=bool))

    def _traced_tangent(self) -> casadi.Function:
        """q -> d integrate(q, dv) / d dv at dv = 0 (nq x nv), exact, from the traced integrate."""
        q, dv = casadi.SX.sym("q", self.nq), casadi.SX.sym("dv", self.nv)
        integrate = _integrate_sx(self.model, q, dv)
        return casadi.Function("tangent", [q], [casadi.substitute(casadi.jacobian(integrate, dv), dv,
                                                                  casadi.DM.zeros(self.nv))])

    def _to_q_coordinates(self, q: np.ndarray, jacobian_tangent: np.ndarray) -> np.ndarray:
        """d/dq of a function of the normalised q, from its tangent-space Jacobian (rows, nv).

        With T the tangent map (nq x nv, q (+) dv = q + T dv + ...), the answer is J T^+: T^+ T = I,
        and T^+ is zero along each quaternion itself. A quaternion u of norm r moves by
        Q(u) w for a local rotation w, Q(u) = 1/2 [[u_w I + [u_xyz]x], [-u_xyz^T]], whose columns
        are orthogonal with norm r/2: T^+ = 4 Q^T / r^2 there, R^T for a free-flyer's position."""
        if not self.on_group:
            return jacobian_tangent
        if self.tangent is not None:
            T = np.array(self.tangent(q))
            return jacobian_tangent @ np.linalg.solve(T.T @ T, T.T)
        out = np.empty((jacobian_tangent.shape[0], self.nq))
        for iq, iv, length in self.plain_runs:  # the other joints: q' = v
            out[:, iq: iq + length] = jacobian_tangent[:, iv: iv + length]
        for iq, iv, free_flyer in self.quaternion_joints:
            if free_flyer:
                x, y, z, w = q[iq + 3: iq + 7] / np.sqrt(q[iq + 3: iq + 7] @ q[iq + 3: iq + 7])
                rotation = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
                out[:, iq: iq + 3] = jacobian_tangent[:, iv: iv + 3] @ rotation.T
                iq, iv = iq + 3, iv + 3
            x, y, z, w = q[iq: iq + 4]
            # 4 Q^T / r^2, Q = 1/2 [[w I + [xyz]x], [-xyz^T]]
            inverse = (2.0 / (x * x + y * y + z * z + w * w)) * np.array([[w, z, -y, -x], [-z, w, x, -y], [y, -x, w, -z]])
            out[:, iq: iq + 4] = jacobian_tangent[:, iv: iv + 3] @ inverse
        return out

    def _symmetric(self, upper: np.ndarray) -> np.ndarray:
        """The symmetric matrix of which Pinocchio filled the upper triangle (M, M^-1)."""
        return np.where(self.upper, upper, upper.T)

    def _normalised(self, q: np.ndarray) -> np.ndarray:
        return pin.normalize(self.model, q) if self.on_group else q

    def values(self, args: list[np.ndarray]) -> list[np.ndarray]:
        model, data, name = self.model, self.data, self.recipe.name
        q = self._normalised(args[0])
        if name == "inverse_dynamics":
            return [pin.rnea(model, data, q, args[1], args[2])]
        if name == "forward_dynamics":
            return [pin.aba(model, data, q, args[1], args[2])]
        if name == "center_of_mass":
            pin.centerOfMass(model, data, q, args[1])
            return [data.com[0].copy(), data.vcom[0].copy()]
        fid = self.frame_id
        if name == "frame_placement":
            pin.framesForwardKinematics(model, data, q)
            placement = data.oMf[fid]
            return [placement.translation.copy(), placement.rotation.copy()]
        if name == "frame_velocity":
            pin.forwardKinematics(model, data, q, args[1])
            motion = pin.getFrameVelocity(model, data, fid, self.reference)
            return [motion.linear.copy(), motion.angular.copy()]
        pin.forwardKinematics(model, data, q, args[1], args[2])
        motion = pin.getFrameClassicalAcceleration(model, data, fid, self.reference)
        return [motion.linear.copy(), motion.angular.copy()]

    def jacobians(self, args: list[np.ndarray]) -> list[list[np.ndarray]]:
        """[output][input] Jacobian blocks, each (numel(output), numel(input)), column-major vec."""
        model, data, name = self.model, self.data, self.recipe.name
        q = self._normalised(args[0])
        to_q = self._to_q_coordinates
        if name == "inverse_dynamics":
            dq, dv, da = pin.computeRNEADerivatives(model, data, q, args[1], args[2])
            return [[to_q(args[0], dq), dv, self._symmetric(da)]]
        if name == "forward_dynamics":
            dq, dv, dtau = pin.computeABADerivatives(model, data, q, args[1], args[2])
            return [[to_q(args[0], dq), dv, self._symmetric(dtau)]]
        if name == "center_of_mass":
            v = args[1]
            jcom = np.array(pin.jacobianCenterOfMass(model, data, q))
            pin.computeForwardKinematicsDerivatives(model, data, q, v, np.zeros(self.nv))
            pin.centerOfMass(model, data, q, v)
            dvcom_dq = np.array(pin.getCenterOfMassVelocityDerivatives(model, data))
            return [[to_q(args[0], jcom), np.zeros((3, self.nv))], [to_q(args[0], dvcom_dq), jcom]]
        fid = self.frame_id
        if name == "frame_placement":
            pin.computeJointJacobians(model, data, q)
            pin.updateFramePlacements(model, data)
            jacobian = np.array(pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED))
            rotation = data.oMf[fid].rotation
            # d R / d dv_k = skew(omega_k) R, omega_k the world-axes angular column k; vec column-major
            d_rotation = (_skew_columns(jacobian[3:]) @ rotation).transpose(0, 2, 1).reshape(self.nv, 9).T
            return [[to_q(args[0], jacobian[:3])], [to_q(args[0], d_rotation)]]
        v = args[1]
        a = args[2] if name == "frame_acceleration" else np.zeros(self.nv)
        pin.computeForwardKinematicsDerivatives(model, data, q, v, a)
        aligned = self.reference == pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        # Pinocchio's derivatives in LOCAL_WORLD_ALIGNED leave out the turning of the axes; those
        # in LOCAL, rotated by the product rule, are the derivatives of what the bridge traces
        reference = pin.ReferenceFrame.LOCAL if aligned else self.reference
        if name == "frame_velocity":
            v_dq, v_dv = (np.array(m) for m in pin.getFrameVelocityDerivatives(model, data, fid, reference))
            motion = pin.getFrameVelocity(model, data, fid, reference)
            values = [motion.linear, motion.angular]
            blocks = [[v_dq[:3], v_dv[:3]], [v_dq[3:], v_dv[3:]]]
            jacobian = v_dv
        else:
            v_dq, a_dq, a_dv, a_da = (np.array(m) for m in pin.getFrameAccelerationDerivatives(model, data, fid, reference))
            v_dv = a_da  # v = J v and a = J a + ..., so d v / d v = J = d a / d a
            motion = pin.getFrameVelocity(model, data, fid, reference)
            linear, angular = motion.linear, motion.angular
            # classical: a_lin + omega x v_lin; its derivative adds omega x dv_lin - v_lin x domega
            w, u = _skew(angular), _skew(linear)
            lin_dq = a_dq[:3] + w @ v_dq[:3] - u @ v_dq[3:]
            lin_dv = a_dv[:3] + w @ v_dv[:3] - u @ v_dv[3:]
            classical = pin.getFrameClassicalAcceleration(model, data, fid, reference)
            values = [classical.linear, classical.angular]
            blocks = [[lin_dq, lin_dv, a_da[:3]], [a_dq[3:], a_dv[3:], a_da[3:]]]
            jacobian = a_da
        if aligned:
            pin.updateFramePlacements(model, data)
            rotation = data.oMf[fid].rotation
            turning = rotation @ jacobian[3:]  # the world-axes angular velocity per unit dv
            for value, row in zip(values, blocks):
                rotated = rotation @ value
                row[:] = [rotation @ block for block in row]
                row[0] = row[0] - _skew(rotated) @ turning  # d(R x) = R dx + omega x (R x)
        return [[to_q(args[0], row[0]), *row[1:]] for row in blocks]


def _integrate_sx(model: pin.Model, q: casadi.SX, dv: casadi.SX) -> casadi.SX:
    """integrate(q, dv) traced on SX through the bridge's own function (the model's archive)."""
    function = build_function(model.saveToString(), "integrate", -1, "local_world_aligned", "integrate", model.name)
    return function(q, dv)


def _read(buffer, entry: tuple[str, int, int]) -> np.ndarray:
    """An input of a callback as a numpy vector (None, CasADi's structural zero, as zeros)."""
    if buffer is None:
        return np.zeros(entry[1] * entry[2])
    return np.frombuffer(buffer, dtype=float).copy()


def _write(buffer, value) -> None:
    """A matrix into a callback's output buffer (CasADi's dense column-major order; a pattern of
    whole columns stores its nonzeros in that order too)."""
    value = np.asarray(value, dtype=float)
    if value.ndim < 2:
        np.frombuffer(buffer, dtype=float)[:] = value
    else:
        np.frombuffer(buffer, dtype=float).reshape(value.shape[1], value.shape[0]).T[:] = value


class _Jacobian(casadi.Callback):
    """The Jacobian of an AnalyticalFunction, as CasADi asks for it: inputs are the function's
    inputs then its outputs; outputs, for each output and then each input, the dense block
    "jac_<output>_<input>"."""

    def __init__(self, name: str, parent: AnalyticalFunction, options: dict):
        casadi.Callback.__init__(self)
        self.parent = parent
        self.construct(name, options)

    def get_n_in(self):
        return len(self.parent.inputs) + len(self.parent.outputs)

    def get_n_out(self):
        return len(self.parent.inputs) * len(self.parent.outputs)

    def get_name_in(self, i):
        inputs = self.parent.inputs + [("out_" + n, r, c) for n, r, c in self.parent.outputs]
        return inputs[i][0]

    def get_name_out(self, k):
        i, j = divmod(k, len(self.parent.inputs))
        return f"jac_{self.parent.outputs[i][0]}_{self.parent.inputs[j][0]}"

    def get_sparsity_in(self, i):
        entries = self.parent.inputs + self.parent.outputs
        return casadi.Sparsity.dense(entries[i][1], entries[i][2])

    def get_sparsity_out(self, k):
        return self.pattern(self.parent, *divmod(k, len(self.parent.inputs)))

    @staticmethod
    def pattern(parent: AnalyticalFunction, i: int, j: int) -> casadi.Sparsity:
        """The structure of d output i / d input j: whole columns, those `parent.columns` keeps."""
        out, inp = parent.outputs[i], parent.inputs[j]
        rows, columns = out[1] * out[2], inp[1] * inp[2]
        kept = parent.columns(j)
        if kept is None:
            return casadi.Sparsity.dense(rows, columns)
        pattern = np.zeros((rows, columns))
        pattern[:, kept] = 1
        return casadi.sparsify(casadi.DM(pattern)).sparsity()

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        parent = self.parent
        inputs = [_read(arg[i], parent.inputs[i]) for i in range(len(parent.inputs))]
        with parent.evaluator.lock:
            blocks = parent.evaluator.jacobians(inputs)
        n_in = len(parent.inputs)
        for i, row in enumerate(blocks):
            for j, block in enumerate(row):
                if res[i * n_in + j] is not None:  # None: a block CasADi did not ask for
                    kept = parent.columns(j)
                    _write(res[i * n_in + j], block if kept is None else block[:, kept])
        return 0


def _accumulate(total: np.ndarray, jacobian: np.ndarray, seed: np.ndarray) -> None:
    """total += jacobian @ seed. CasADi's seeds for a Jacobian by graph colouring are mostly
    unit vectors, one nonzero per direction: then the product is a gather of columns (measured:
    the dense product was most of an NLP Jacobian's time at 42 degrees of freedom)."""
    rows, directions = np.nonzero(seed)
    if rows.size and rows.size <= seed.shape[1] and np.unique(directions).size == rows.size:
        total[:, directions] += jacobian[:, rows] * seed[rows, directions]
    elif rows.size:
        total += jacobian @ seed


class _Sweep(casadi.Callback):
    """Directional derivatives of an AnalyticalFunction from its Jacobian, in NumPy: forward
    (J times `directions` seeds of the inputs) or reverse (J^T times seeds of the outputs).

    CasADi builds an NLP's Jacobian and gradients from such sweeps; given these, it calls one per
    node instead of multiplying the Jacobian callback's output by the seeds in its own virtual
    machine (measured: half the time of a mapped inverse-dynamics Jacobian)."""

    def __init__(self, name: str, parent: AnalyticalFunction, directions: int, reverse: bool, options: dict):
        casadi.Callback.__init__(self)
        self.parent, self.directions, self.reverse = parent, directions, reverse
        self.construct(name, options)

    def _seeded(self):
        return self.parent.outputs if self.reverse else self.parent.inputs

    def _swept(self):
        return self.parent.inputs if self.reverse else self.parent.outputs

    def get_n_in(self):
        return len(self.parent.inputs) + len(self.parent.outputs) + len(self._seeded())

    def get_n_out(self):
        return len(self._swept())

    def get_name_in(self, i):
        parent, prefix = self.parent, "adj_" if self.reverse else "fwd_"
        names = ([n for n, _, _ in parent.inputs] + ["out_" + n for n, _, _ in parent.outputs]
                 + [prefix + n for n, _, _ in self._seeded()])
        return names[i]

    def get_name_out(self, i):
        return ("adj_" if self.reverse else "fwd_") + self._swept()[i][0]

    def get_sparsity_in(self, i):
        nominal = self.parent.inputs + self.parent.outputs
        if i < len(nominal):
            return casadi.Sparsity.dense(nominal[i][1], nominal[i][2])
        _, rows, columns = self._seeded()[i - len(nominal)]
        return casadi.Sparsity.dense(rows, columns * self.directions)

    def get_sparsity_out(self, i):
        _, rows, columns = self._swept()[i]
        return casadi.Sparsity.dense(rows, columns * self.directions)

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        parent = self.parent
        n_in, n_nominal = len(parent.inputs), len(parent.inputs) + len(parent.outputs)
        inputs = [_read(arg[i], parent.inputs[i]) for i in range(n_in)]
        seeds = [None if arg[n_nominal + k] is None else
                 np.frombuffer(arg[n_nominal + k], dtype=float).reshape(self.directions, rows * columns).T
                 for k, (_, rows, columns) in enumerate(self._seeded())]
        if all(seed is None for seed in seeds):
            for r in res:
                if r is not None:
                    np.frombuffer(r, dtype=float)[:] = 0.0
            return 0
        with parent.evaluator.lock:
            blocks = parent.evaluator.jacobians(inputs)  # [output][input]
        for k, r in enumerate(res):
            if r is None:
                continue
            _, rows, columns = self._swept()[k]
            total = np.zeros((rows * columns, self.directions))
            for m, seed in enumerate(seeds):
                if seed is not None:
                    _accumulate(total, blocks[m][k].T if self.reverse else blocks[k][m], seed)
            np.frombuffer(r, dtype=float).reshape(self.directions, rows * columns).T[:] = total
        return 0


class AnalyticalFunction(casadi.Callback):
    """A model function evaluated by Pinocchio, whose Jacobian is Pinocchio's analytical one.

    Build it through `analytical_function` (which keeps it alive: CasADi holds a callback by a
    plain pointer, so a callback freed while a graph still calls it would crash the process)."""

    def __init__(self, recipe: Recipe):
        casadi.Callback.__init__(self)
        self.recipe = recipe
        self.evaluator = _Evaluator(recipe)
        self.inputs, self.outputs = _signature(recipe, self.evaluator.nq, self.evaluator.nv)
        self.jacobian_callbacks: list[casadi.Callback] = []  # kept alive with their parent
        self.supported = self._supported_columns()
        self.construct(f"{recipe.name}_analytical_{recipe.digest}", {})

    def _supported_columns(self) -> tuple[np.ndarray, np.ndarray] | None:
        """A frame function's nonzero Jacobian columns: (entries of q, entries of v) of the joints
        between the world and the frame; None (dense) for the whole-model functions."""
        if self.recipe.frame_id < 0:
            return None
        model = self.evaluator.model
        parent = model.frames[self.recipe.frame_id].parentJoint
        joints = [model.joints[i] for i in model.supports[parent] if i > 0]
        in_q = np.array(sorted(j.idx_q + k for j in joints for k in range(j.nq)), dtype=int)
        in_v = np.array(sorted(j.idx_v + k for j in joints for k in range(j.nv)), dtype=int)
        return in_q, in_v

    def columns(self, j: int) -> np.ndarray | None:
        """The nonzero columns of every output's Jacobian with respect to input j (None: all)."""
        if self.supported is None:
            return None
        return self.supported[0] if self.inputs[j][0] == "q" else self.supported[1]

    def get_n_in(self):
        return len(self.inputs)

    def get_n_out(self):
        return len(self.outputs)

    def get_name_in(self, i):
        return self.inputs[i][0]

    def get_name_out(self, i):
        return self.outputs[i][0]

    def get_sparsity_in(self, i):
        return casadi.Sparsity.dense(self.inputs[i][1], self.inputs[i][2])

    def get_sparsity_out(self, i):
        return casadi.Sparsity.dense(self.outputs[i][1], self.outputs[i][2])

    def has_eval_buffer(self):
        return True

    def eval_buffer(self, arg, res):
        inputs = [_read(arg[i], self.inputs[i]) for i in range(len(self.inputs))]
        with self.evaluator.lock:
            values = self.evaluator.values(inputs)
        for i, value in enumerate(values):
            if res[i] is not None:
                _write(res[i], value)
        return 0

    def has_jacobian(self):
        return True

    def has_forward(self, directions):
        return True

    def get_forward(self, directions, name, inames, onames, opts):
        callback = _Sweep(name, self, directions, False, opts)
        self.jacobian_callbacks.append(callback)
        return callback

    def has_reverse(self, directions):
        return True

    def get_reverse(self, directions, name, inames, onames, opts):
        callback = _Sweep(name, self, directions, True, opts)
        self.jacobian_callbacks.append(callback)
        return callback

    def has_jac_sparsity(self, output, input):
        return self.supported is not None

    def get_jac_sparsity(self, output, input, symmetric):
        return _Jacobian.pattern(self, output, input)

    def get_jacobian(self, name, inames, onames, opts):
        callback = _Jacobian(name, self, opts)
        self.jacobian_callbacks.append(callback)  # kept alive with its parent
        return callback


def _symbolic(args) -> bool:
    return any(isinstance(arg, casadi.SX) for arg in args)


class AnalyticalCheckedFunction(CheckedFunction):
    """The CheckedFunction of an analytical function (a callback, an external function or, for
    the frames and the centre of mass on the external backend, the traced function): checked
    input sizes, pickled as its recipe.

    A callback or external function takes numbers and casadi.MX only. Called on casadi.SX (a
    module that builds its own SX function of a frame's position, a problem whose modules are not
    MX-ready), it gives the bridge's traced function instead, which has the same values: so SX
    code keeps working and only MX graphs hold callbacks or external functions."""

    def __init__(self, function: casadi.Function, label: str, source: str, recipe: Recipe):
        super().__init__(function, label, source)
        self.recipe = recipe
        self.callback = function if isinstance(function, AnalyticalFunction) else None

    def __reduce__(self):
        return analytical_function, (self.recipe,)

    @property
    def symbolic(self) -> CheckedFunction:
        """The bridge's traced function of the same recipe (built on first use, then cached)."""
        return _traced(self.recipe)

    def __call__(self, *args, **kwargs):
        if _symbolic(args) or _symbolic(kwargs.values()):
            return self.symbolic(*args, **kwargs)
        return super().__call__(*args, **kwargs)

    def map(self, *args, **kwargs):
        return _MappedAnalytical(super().map(*args, **kwargs), self.symbolic, args, kwargs)


class _MappedAnalytical(casadi.Function):
    """A map of an analytical function that, called on casadi.SX, maps the traced one instead."""

    def __init__(self, mapped: casadi.Function, symbolic: CheckedFunction, args: tuple, kwargs: dict):
        super().__init__(mapped)
        self._symbolic, self._map_args, self._map_kwargs = symbolic, args, kwargs

    def __call__(self, *args, **kwargs):
        if _symbolic(args) or _symbolic(kwargs.values()):
            return self._symbolic.map(*self._map_args, **self._map_kwargs)(*args, **kwargs)
        return super().__call__(*args, **kwargs)

    def __reduce__(self):
        raise TypeError("a mapped analytical function does not pickle; pickle the model function and map it again")


_TRACED: dict[Recipe, CheckedFunction] = {}


def _traced(recipe: Recipe) -> CheckedFunction:
    key = Recipe(recipe.archive, recipe.name, recipe.frame_id, recipe.reference)
    if key not in _TRACED:
        _TRACED[key] = build_function(recipe.archive, recipe.name, recipe.frame_id, recipe.reference,
                                      recipe.label or recipe.name, recipe.source)
    return _TRACED[key]


# Every callback and external function built in this process, by recipe: never freed (CasADi
# holds a callback by a plain pointer; an external function holds a slot of the bridge).
_CALLBACKS: dict[Recipe, casadi.Function] = {}
_CALLBACKS_LOCK = threading.Lock()


def _backend(recipe: Recipe) -> str:
    backend = recipe.backend or DEFAULT_BACKEND
    if backend not in BACKENDS:
        raise ModelError(f"unknown analytical backend '{backend}'; choose one of {', '.join(BACKENDS)}")
    if backend == "external" and not has_external_functions():
        return "callback"
    return backend


def _quaternions(archive: str) -> list[int] | None:
    """The q index of every quaternion (free flyer, spherical joint) of a model; None when a joint
    has a configuration that is neither its velocity's integral nor a quaternion."""
    model = pin.Model()
    model.loadFromString(archive)
    found = []
    for joint in model.joints[1:]:
        if joint.nq == joint.nv:
            continue
        kind = joint.shortname()
        if kind == "JointModelFreeFlyer":
            found.append(joint.idx_q + 3)
        elif kind == "JointModelSpherical":
            found.append(joint.idx_q)
        else:
            return None
    return found


def _normalised_traced(recipe: Recipe, quaternions: list[int]) -> casadi.Function:
    """The traced function of the quaternions normalised: the analytical path's convention (values
    at the normalised q, no derivative along a quaternion) with CasADi's exact second derivatives."""
    traced = _traced(recipe)
    inputs = [casadi.SX.sym(traced.name_in(i), traced.sparsity_in(i)) for i in range(traced.n_in())]
    q = inputs[0]
    pieces, start = [], 0
    for index in quaternions:
        pieces += [q[start:index], q[index:index + 4] / casadi.norm_2(q[index:index + 4])]
        start = index + 4
    pieces.append(q[start:])
    outputs = traced.call([casadi.vertcat(*pieces), *inputs[1:]])
    return casadi.Function(f"{recipe.name}_normalised_{recipe.digest}", inputs, outputs,
                           traced.name_in(), traced.name_out())


def _build(recipe: Recipe, backend: str) -> casadi.Function:
    label = recipe.label or recipe.name
    if backend == "callback":
        return AnalyticalFunction(recipe)
    if recipe.name not in EXTERNAL_FUNCTIONS:
        # frames and the centre of mass: see the module's docstring
        quaternions = _quaternions(recipe.archive)
        if quaternions is None:
            return AnalyticalFunction(recipe)
        return _normalised_traced(recipe, quaternions) if quaternions else _traced(recipe)
    try:
        return external_function(recipe.archive, recipe.name, label, recipe.source)
    except ModelError:
        # a joint the external functions do not handle (bridge/external.cpp): the callbacks
        # handle every joint, through the traced tangent map
        return AnalyticalFunction(recipe)


def analytical_function(recipe: Recipe) -> AnalyticalCheckedFunction:
    """The analytical function of `recipe`, built once per process."""
    _signature(recipe, 0, 0)  # an unknown name is refused before a model is read
    backend = _backend(recipe)
    key = Recipe(recipe.archive, recipe.name, recipe.frame_id, recipe.reference, backend=backend)
    with _CALLBACKS_LOCK:
        if key not in _CALLBACKS:
            _CALLBACKS[key] = _build(recipe, backend)
        function = _CALLBACKS[key]
    label = recipe.label or recipe.name
    return AnalyticalCheckedFunction(function, label, recipe.source, recipe)


def _encoded(text: str) -> str:
    """`text` as it appears in a CasADi serialization (each byte as two letters, low half first)."""
    return "".join(chr(97 + (byte & 15)) + chr(97 + (byte >> 4)) for byte in text.encode())


_EXTERNAL_IN_SERIALIZED = _encoded(EXTERNAL_PREFIX)


def holds_externals(function: casadi.Function) -> bool:
    """Whether `function` (an NLP's x -> (f, g)) calls one of the bridge's external functions: it
    then has exact first and second derivatives, and no C code of its own (the code would call
    symbols of the bridge, which a compiled library cannot reach)."""
    return _EXTERNAL_IN_SERIALIZED in function.serialize()
