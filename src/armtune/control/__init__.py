"""Controllers: the PD family (computed torque, cascade, independent joint) and their extensions, the
fuzzy inference (:mod:`~armtune.control.fuzzy`) and the gain scheduler's rule tables
(:mod:`~armtune.control.rules`)."""

from armtune.control.base import Controller, ParameterSpec, Scheduling
from armtune.control.cascade import CascadePD
from armtune.control.fuzzy import FuzzySystem, GaussianSets, default_sets
from armtune.control.fuzzy_pd import FuzzyPD, scaling_from_errors
from armtune.control.ilc import GainSchedule, IterativeLearningPD, QFilter, ilc_gains
from armtune.control.pd import ComputedTorquePD, IndependentJointPD
from armtune.control.rules import SchedulerRules, available_rules

__all__ = [
    "CascadePD",
    "ComputedTorquePD",
    "Controller",
    "FuzzyPD",
    "FuzzySystem",
    "GainSchedule",
    "GaussianSets",
    "IndependentJointPD",
    "IterativeLearningPD",
    "ParameterSpec",
    "QFilter",
    "SchedulerRules",
    "Scheduling",
    "available_rules",
    "default_sets",
    "ilc_gains",
    "scaling_from_errors",
]
