"""Controller building blocks (fuzzy basis, Nussbaum functions) and the schemes."""

from .base import Controller
from .fuzzy import GaussianFuzzyBasis
from .nussbaum import ExpSquaredCos, FixedGain, KappaCosSqrt, KappaSquaredCos, KappaSquaredSin, Nussbaum, nussbaum
from .scheme1 import ALPHA_DOT_MODES, Scheme1
from .scheme2 import RECONSTRUCTION_NOTE, Scheme2

__all__ = [
    "ALPHA_DOT_MODES",
    "Controller",
    "ExpSquaredCos",
    "FixedGain",
    "GaussianFuzzyBasis",
    "KappaCosSqrt",
    "KappaSquaredCos",
    "KappaSquaredSin",
    "Nussbaum",
    "RECONSTRUCTION_NOTE",
    "Scheme1",
    "Scheme2",
    "nussbaum",
]
