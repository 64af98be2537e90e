"""spacetime: spacetime constraints for biomechanics, motion and joint torques found together."""

from .compass_walker import CompassWalkerParameters, compass_walker_urdf, write_compass_walker
from .constraints import (Duration, FixedState, HeelStrike, JointRange, JointVelocityRange, Periodicity,
                          SwingFootClearance, TorqueRange)
from .limit_cycle import LimitCycle, find_limit_cycle, floquet_multipliers, poincare_map
from .errors import ModelError, ProblemError, ResultsError, SolverError, SpacetimeError
from .model import ROOTS, Model
from .modules import Module, register
from .objectives import TorqueSquared
from .problem import Problem, linear_walker_guess
from .problem_file import LoadedProblem, available_problems, load_problem
from .results import Results, Trajectory, load_results, simulation_results, solution_results, write_results
from .simulate import Simulation, Step, heel_strike_report, seed_forward_run
from .solve import Solution, solve, solve_multistart
from .transcription import FiniteDifferences, Guess, Nodes, Trapezoidal
from .walker import Walker, slope_gravity

__all__ = [
    "CompassWalkerParameters",
    "Duration",
    "FiniteDifferences",
    "FixedState",
    "Guess",
    "HeelStrike",
    "JointRange",
    "JointVelocityRange",
    "LimitCycle",
    "LoadedProblem",
    "Model",
    "ModelError",
    "Module",
    "Nodes",
    "Periodicity",
    "Problem",
    "ProblemError",
    "ROOTS",
    "Results",
    "ResultsError",
    "Simulation",
    "Solution",
    "SolverError",
    "SpacetimeError",
    "Step",
    "SwingFootClearance",
    "TorqueRange",
    "TorqueSquared",
    "Trapezoidal",
    "Trajectory",
    "Walker",
    "available_problems",
    "compass_walker_urdf",
    "find_limit_cycle",
    "floquet_multipliers",
    "heel_strike_report",
    "linear_walker_guess",
    "load_problem",
    "load_results",
    "poincare_map",
    "register",
    "seed_forward_run",
    "simulation_results",
    "slope_gravity",
    "solution_results",
    "solve",
    "solve_multistart",
    "write_compass_walker",
    "write_results",
]
