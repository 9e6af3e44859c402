"""Exception types of armtune.

Every failure a user can cause has its own type, so that callers (and the CLI, which turns any
``ArmtuneError`` into one line and exit status 2) can tell them apart. Each message names the fix.
All types derive from :class:`ArmtuneError` and from the closest built-in type (``ValueError``,
``FileNotFoundError``, ...), so ``except ValueError`` keeps working for generic callers.
"""

from __future__ import annotations


class ArmtuneError(Exception):
    """Base class of every error armtune raises on purpose."""


# --- robot models ---------------------------------------------------------------------------
class ModelError(ArmtuneError, ValueError):
    """A robot model's parameters are invalid."""


class InvalidDHTableError(ModelError):
    """A Denavit-Hartenberg table has the wrong shape, columns or non-finite entries."""


class InvalidMassError(ModelError):
    """A link mass is negative, zero where it must not be, or non-finite."""


class InvalidInertiaError(ModelError):
    """An inertia tensor is not symmetric positive definite or breaks the triangle inequality."""


class InvalidLimitsError(ModelError):
    """Joint, velocity or effort limits are inconsistent (lower > upper, negative, NaN)."""


class URDFError(ModelError):
    """A URDF file does not parse, or describes something armtune cannot model."""


class MJCFError(ModelError):
    """An MJCF file does not compile, or describes something armtune cannot model."""


class UnsupportedJointError(URDFError, MJCFError):
    """A joint type in the chain that armtune does not model (only revolute chains are supported)."""


# --- kinematics and trajectories ------------------------------------------------------------
class KinematicsError(ArmtuneError, ValueError):
    """Bad input to a kinematics routine (wrong shape, non-finite pose)."""


class IKError(KinematicsError):
    """Inverse kinematics did not converge to the requested pose within tolerance."""


class TrajectoryError(ArmtuneError, ValueError):
    """A trajectory request is malformed (shapes, times, boundary conditions)."""


class ViaPointTimeError(TrajectoryError):
    """Via-point times are not strictly increasing."""


class LimitViolationError(TrajectoryError):
    """A reference motion leaves the joint position or velocity limits of the robot."""


# --- simulation, control, optimisation, experiments ----------------------------------------
class SimulationError(ArmtuneError, ValueError):
    """A simulation request is malformed (shapes, step size, unknown integrator)."""


class ControllerError(ArmtuneError, ValueError):
    """A controller's parameters are invalid."""


class FuzzyError(ArmtuneError, ValueError):
    """A fuzzy system is malformed, or was given a non-finite input."""


class FuzzyFileError(FuzzyError):
    """A fuzzy system file (MATLAB .fis, fuzzylite .fll) is malformed, or holds a system that the
    requested form cannot express; the message names the file, the line and the key."""


class OptimizationError(ArmtuneError, ValueError):
    """An optimisation problem or algorithm setting is invalid (bounds, budget, population)."""


class ConfigError(ArmtuneError, ValueError):
    """An experiment configuration is invalid; the message names the field, value and what is allowed."""


class ResultsError(ArmtuneError, FileNotFoundError):
    """A results folder or checkpoint is missing or unreadable."""


class CampaignError(ArmtuneError, RuntimeError):
    """A campaign task raised; the message names its config, seed and error on one line.

    ``failures`` holds every failed task (:class:`armtune.campaign.TaskFailure`, with tracebacks).
    """

    def __init__(self, message: str, failures: tuple = ()) -> None:
        super().__init__(message)
        self.failures = tuple(failures)


# --- optimisation details (issue 4) ---------------------------------------------------------
class InvalidBoundsError(OptimizationError):
    """Box bounds are malformed: wrong shape, non-finite, or a lower bound above its upper bound."""


class BudgetError(OptimizationError):
    """A termination budget is missing, non-positive, or too small for one iteration of the algorithm."""


class PopulationSizeError(OptimizationError):
    """A population is too small for the algorithm (e.g. the four DBO roles need one beetle each)."""


# --- disturbances and metrics (issue 3) ----------------------------------------------------
class DisturbanceError(ArmtuneError, ValueError):
    """A disturbance, sensor-noise or model-mismatch request is malformed (shapes, rates, NaN)."""


class MetricsError(ArmtuneError, ValueError):
    """Tracking metrics were asked of malformed or non-finite time series."""


# --- stopping -------------------------------------------------------------------------------
class Terminated(KeyboardInterrupt):
    """The process was asked to stop (SIGTERM). Raised where the run is, like the ``KeyboardInterrupt`` of
    Ctrl-C and handled wherever that is (running tasks checkpointed, the manifest marked
    ``interrupted``), so that a run stopped by a scheduler or ``kill`` resumes as one stopped by Ctrl-C."""
