"""Controller building blocks (fuzzy basis, Nussbaum functions) and the schemes."""

from .fuzzy import GaussianFuzzyBasis
from .nussbaum import ExpSquaredCos, KappaCosSqrt, KappaSquaredCos, KappaSquaredSin, Nussbaum, nussbaum
from .scheme1 import ALPHA_DOT_MODES, Controller, Scheme1

__all__ = [
    "ALPHA_DOT_MODES",
    "Controller",
    "ExpSquaredCos",
    "GaussianFuzzyBasis",
    "KappaCosSqrt",
    "KappaSquaredCos",
    "KappaSquaredSin",
    "Nussbaum",
    "Scheme1",
    "nussbaum",
]
