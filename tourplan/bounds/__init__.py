"""Certified lower bounds on the optimal mission time (issue 14): how good a plan is."""

from .bound import LowerBound, lower_bound

__all__ = ["LowerBound", "lower_bound"]
