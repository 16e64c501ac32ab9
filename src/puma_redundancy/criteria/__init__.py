"""Optimisation criteria (value, gradient, Hessian), registered by name."""

from . import joint_norms, joint_range, obstacle_penalty, singularity_measures  # noqa: F401  (register)
from .criterion import CRITERIA, Criterion, criterion_builder, make_criterion, register_criterion

__all__ = ["CRITERIA", "Criterion", "criterion_builder", "make_criterion", "register_criterion"]
