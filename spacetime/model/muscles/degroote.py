"""The DeGroote-Fregly 2016 muscle (De Groote et al. 2016, Ann Biomed Eng 44(10)) as OpenSim 4 defines it.

Curves, with normalised fibre length l~ = l / l_opt and normalised fibre velocity v~ = v / (v_max l_opt)
(v_max in optimal lengths per second, shortening negative):

- active force-length: the sum of three Gaussian-like terms b1 exp(-(x - b2)^2 / (2 (b3 + b4 x)^2)) of
  x = (l~ - 1) / w + 1, w the active_force_width_scale (1 in the paper);
- passive force-length: (exp(kPE (l~ - 1) / e0) - exp(kPE (0.2 - 1) / e0)) / (exp(kPE) - exp(kPE (0.2 - 1) / e0)),
  kPE = 4, e0 the passive_fiber_strain_at_one_norm_force (0.6), zero at l~ = 0.2 and one at l~ = 1 + e0;
- force-velocity: d1 ln(d2 v~ + d3 + sqrt((d2 v~ + d3)^2 + 1)) + d4, which is one at v~ = 0 and zero at
  v~ = -1, and its inverse v~ = (sinh((f - d4) / d1) - d3) / d2;
- tendon force-length: c1 exp(kT (l~T - c2)) - c3 with kT = ln((1 + c3) / c1) / (1 + eT - c2), eT the
  tendon_strain_at_one_norm_force, so that the tendon bears one maximal isometric force at strain eT;
- fibre damping: fiber_damping times v~, in units of the maximal isometric force;
- pennation at constant fibre height h = l_opt sin(alpha_opt): cos(alpha) = (l_MT - l_T) / l for a
  rigid tendon, with l = sqrt((l_MT - l_T)^2 + h^2).

The constants (b, c, d, kPE) are OpenSim's, which adjusted the published ones slightly so that the
active curve passes through (1, 1) and the force-velocity curve through (-1, 0) and (0, 1).

Rigid tendon (ignore_tendon_compliance): l_T is the tendon slack length, the fibre velocity is the
muscle-tendon lengthening velocity times cos(alpha), and the tendon force is
(a f_L f_V + f_PE + damping v~) cos(alpha) F_max.

Compliant tendon, with the normalised tendon force F~T as the state (De Groote et al.'s formulations
1 and 3, as OpenSim and Moco): the tendon length is l_s times the inverse tendon curve at F~T, the
fibre takes the rest of the muscle-tendon length, and the tendon force is F~T F_max. Explicit form
(OpenSim's default mode): the force-velocity multiplier that balances the tendon,
(F~T / cos(alpha) - f_PE) / (a f_L) (fibre damping left out of the balance, as in OpenSim), gives the
fibre velocity through the inverse curve, and dF~T/dt is the tendon's normalised velocity times the
tendon curve's slope. Implicit form (Moco's, for optimal control): dF~T/dt is a variable, it gives the
tendon velocity and so the fibre velocity, and the equilibrium residual
F~T - (a f_L f_V + f_PE + damping v~) cos(alpha) is constrained to zero.

Activation dynamics as OpenSim's: da/dt = [(f + 1/2) / (tau_a (1/2 + 3a/2)) + (1/2 - f)(1/2 + 3a/2) / tau_d] (e - a)
with f = tanh(b (e - a)) / 2, b the activation_dynamics_smoothing (0.1 by default, as in the paper;
OpenSim recommends 10 for time constants closer to the nominal ones).
"""

from __future__ import annotations

import dataclasses
import math

import casadi

# Active force-length: three Gaussian-like curves (b1, b2, b3, b4) each.
ACTIVE_FORCE_LENGTH = ((0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
                       (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
                       (0.1, 1.0, 0.353553390593274, 0.0))
PASSIVE_EXPONENT = 4.0  # kPE
MIN_NORMALIZED_FIBER_LENGTH = 0.2  # where the passive force is zero
MAX_NORMALIZED_FIBER_LENGTH = 1.8
TENDON = (0.200, 1.0, 0.200)  # c1, c2, c3
FORCE_VELOCITY = (-0.3211346127989808, -8.149, -0.374, 0.8825327733249912)  # d1 .. d4
MIN_NORMALIZED_TENDON_FORCE, MAX_NORMALIZED_TENDON_FORCE = 0.0, 5.0


@dataclasses.dataclass(frozen=True)
class DeGrooteFregly2016Muscle:
    """One muscle's parameters as in an .osim file (OpenSim's defaults where the file gives none)."""

    name: str
    max_isometric_force: float = 1000.0  # N
    optimal_fiber_length: float = 0.1  # m
    tendon_slack_length: float = 0.2  # m
    pennation_angle_at_optimal: float = 0.0  # rad
    max_contraction_velocity: float = 10.0  # optimal fibre lengths per second
    activation_time_constant: float = 0.015  # s
    deactivation_time_constant: float = 0.060  # s
    activation_dynamics_smoothing: float = 0.1
    default_activation: float = 0.5
    default_normalized_tendon_force: float = 0.5
    active_force_width_scale: float = 1.0
    fiber_damping: float = 0.0
    passive_fiber_strain_at_one_norm_force: float = 0.6
    tendon_strain_at_one_norm_force: float = 0.049
    ignore_passive_fiber_force: bool = False
    ignore_tendon_compliance: bool = False
    ignore_activation_dynamics: bool = False
    min_control: float = 0.0
    max_control: float = 1.0

    # --- curves -------------------------------------------------------------------------------
    def active_force_length_multiplier(self, normalized_fiber_length):
        x = (normalized_fiber_length - 1.0) / self.active_force_width_scale + 1.0
        total = 0
        for b1, b2, b3, b4 in ACTIVE_FORCE_LENGTH:
            total = total + b1 * casadi.exp(-0.5 * (x - b2) ** 2 / (b3 + b4 * x) ** 2)
        return total

    def passive_force_multiplier(self, normalized_fiber_length):
        if self.ignore_passive_fiber_force:
            return 0 * normalized_fiber_length
        e0 = self.passive_fiber_strain_at_one_norm_force
        offset = math.exp(PASSIVE_EXPONENT * (MIN_NORMALIZED_FIBER_LENGTH - 1.0) / e0)
        return (casadi.exp(PASSIVE_EXPONENT * (normalized_fiber_length - 1.0) / e0) - offset) / \
            (math.exp(PASSIVE_EXPONENT) - offset)

    @staticmethod
    def force_velocity_multiplier(normalized_fiber_velocity):
        d1, d2, d3, d4 = FORCE_VELOCITY
        t = d2 * normalized_fiber_velocity + d3
        return d1 * casadi.log(t + casadi.sqrt(t ** 2 + 1.0)) + d4

    @staticmethod
    def force_velocity_inverse(force_velocity_multiplier):
        d1, d2, d3, d4 = FORCE_VELOCITY
        return (casadi.sinh(1.0 / d1 * (force_velocity_multiplier - d4)) - d3) / d2

    @property
    def tendon_stiffness_parameter(self) -> float:
        c1, c2, c3 = TENDON
        return math.log((1.0 + c3) / c1) / (1.0 + self.tendon_strain_at_one_norm_force - c2)

    def tendon_force_multiplier(self, normalized_tendon_length):
        c1, c2, c3 = TENDON
        return c1 * casadi.exp(self.tendon_stiffness_parameter * (normalized_tendon_length - c2)) - c3

    def tendon_force_length_inverse(self, normalized_tendon_force):
        c1, c2, c3 = TENDON
        return casadi.log((1.0 / c1) * (normalized_tendon_force + c3)) / self.tendon_stiffness_parameter + c2

    # --- geometry -----------------------------------------------------------------------------
    @property
    def fiber_width(self) -> float:
        """The constant fibre height (m): l_opt sin(alpha_opt)."""
        return self.optimal_fiber_length * math.sin(self.pennation_angle_at_optimal)

    @property
    def max_contraction_velocity_in_meters_per_second(self) -> float:
        return self.max_contraction_velocity * self.optimal_fiber_length

    # --- the whole muscle, rigid tendon ---------------------------------------------------------
    def rigid_tendon(self, muscle_tendon_length, lengthening_velocity, activation) -> dict:
        """Every fibre and tendon quantity of the rigid-tendon muscle (SI units, forces in N)."""
        tendon_length = self.tendon_slack_length
        along_tendon = muscle_tendon_length - tendon_length
        fiber_length = casadi.sqrt(along_tendon ** 2 + self.fiber_width ** 2)
        normalized_length = fiber_length / self.optimal_fiber_length
        cos_pennation = along_tendon / fiber_length
        pennation = casadi.asin(self.fiber_width / fiber_length)
        fiber_velocity = lengthening_velocity * cos_pennation
        normalized_velocity = fiber_velocity / self.max_contraction_velocity_in_meters_per_second
        active_fl = self.active_force_length_multiplier(normalized_length)
        passive = self.passive_force_multiplier(normalized_length)
        fv = self.force_velocity_multiplier(normalized_velocity)
        F = self.max_isometric_force
        active_force = F * activation * active_fl * fv
        passive_elastic = F * passive
        damping = F * self.fiber_damping * normalized_velocity
        fiber_force = active_force + passive_elastic + damping
        tendon_force = fiber_force * cos_pennation
        return {
            "muscle_tendon_length": muscle_tendon_length, "lengthening_velocity": lengthening_velocity,
            "tendon_length": tendon_length + 0 * muscle_tendon_length,
            "fiber_length": fiber_length, "normalized_fiber_length": normalized_length,
            "fiber_velocity": fiber_velocity, "normalized_fiber_velocity": normalized_velocity,
            "pennation_angle": pennation, "cos_pennation_angle": cos_pennation,
            "active_force_length_multiplier": active_fl, "passive_force_multiplier": passive,
            "force_velocity_multiplier": fv, "active_fiber_force": active_force,
            "passive_fiber_elastic_force": passive_elastic, "passive_fiber_damping_force": damping,
            "fiber_force": fiber_force, "tendon_force": tendon_force,
            "normalized_tendon_force": tendon_force / F,
        }

    def tendon_force_multiplier_derivative(self, normalized_tendon_length):
        c1, c2, _ = TENDON
        k = self.tendon_stiffness_parameter
        return c1 * k * casadi.exp(k * (normalized_tendon_length - c2))

    # --- the whole muscle, compliant tendon -----------------------------------------------------
    def compliant_tendon(self, muscle_tendon_length, lengthening_velocity, activation, normalized_tendon_force,
                         normalized_tendon_force_derivative=None) -> dict:
        """Every fibre and tendon quantity with a compliant tendon at normalised tendon force F~T: the
        explicit form without `normalized_tendon_force_derivative` (then "normalized_tendon_force_rate"
        is dF~T/dt), the implicit form with it (then "equilibrium_residual" is to be zero)."""
        F, lts = self.max_isometric_force, self.tendon_slack_length
        normalized_tendon_length = self.tendon_force_length_inverse(normalized_tendon_force)
        tendon_length = lts * normalized_tendon_length
        along_tendon = muscle_tendon_length - tendon_length
        fiber_length = casadi.sqrt(along_tendon ** 2 + self.fiber_width ** 2)
        normalized_length = fiber_length / self.optimal_fiber_length
        cos_pennation = along_tendon / fiber_length
        pennation = casadi.asin(self.fiber_width / fiber_length)
        active_fl = self.active_force_length_multiplier(normalized_length)
        passive = self.passive_force_multiplier(normalized_length)
        slope = self.tendon_force_multiplier_derivative(normalized_tendon_length)
        vmax = self.max_contraction_velocity_in_meters_per_second
        if normalized_tendon_force_derivative is None:
            fv = (normalized_tendon_force / cos_pennation - passive) / (activation * active_fl)
            normalized_velocity = self.force_velocity_inverse(fv)
            fiber_velocity = normalized_velocity * vmax
            tendon_velocity = lengthening_velocity - fiber_velocity / cos_pennation
            rate = tendon_velocity / lts * slope
        else:
            tendon_velocity = lts * (normalized_tendon_force_derivative / slope)
            fiber_velocity = (lengthening_velocity - tendon_velocity) * cos_pennation
            normalized_velocity = fiber_velocity / vmax
            fv = self.force_velocity_multiplier(normalized_velocity)
            rate = normalized_tendon_force_derivative
        active_force = F * activation * active_fl * fv
        passive_elastic = F * passive
        damping = F * self.fiber_damping * normalized_velocity
        fiber_force = active_force + passive_elastic + damping
        return {
            "muscle_tendon_length": muscle_tendon_length, "lengthening_velocity": lengthening_velocity,
            "tendon_length": tendon_length, "fiber_length": fiber_length, "normalized_fiber_length": normalized_length,
            "fiber_velocity": fiber_velocity, "normalized_fiber_velocity": normalized_velocity,
            "pennation_angle": pennation, "cos_pennation_angle": cos_pennation,
            "active_force_length_multiplier": active_fl, "passive_force_multiplier": passive,
            "force_velocity_multiplier": fv, "active_fiber_force": active_force,
            "passive_fiber_elastic_force": passive_elastic, "passive_fiber_damping_force": damping,
            "fiber_force": fiber_force, "tendon_force": F * normalized_tendon_force,
            "normalized_tendon_force": normalized_tendon_force + 0 * muscle_tendon_length,
            "tendon_velocity": tendon_velocity, "normalized_tendon_force_rate": rate,
            "equilibrium_residual": normalized_tendon_force - fiber_force * cos_pennation / F,
        }

    # --- activation ---------------------------------------------------------------------------
    def activation_rate(self, excitation, activation):
        """da/dt from excitation e and activation a (OpenSim's smoothed first-order dynamics)."""
        f = 0.5 * casadi.tanh(self.activation_dynamics_smoothing * (excitation - activation))
        z = 0.5 + 1.5 * activation
        rate = (f + 0.5) / (self.activation_time_constant * z) + (0.5 - f) * z / self.deactivation_time_constant
        return rate * (excitation - activation)
