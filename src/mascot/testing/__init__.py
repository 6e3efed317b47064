"""Helpers for checking mascot: an independent plain-NumPy implementation of Scheme 1."""

from .reference import reference_alpha, reference_simulate

__all__ = ["reference_alpha", "reference_simulate"]
