"""Figures drawn from simulation results."""

from .comparison import COMPARISON_FIGURES, comparison_figures
from .figures import PAPER_FIGURES, paper_figures, plot_signal

__all__ = ["COMPARISON_FIGURES", "PAPER_FIGURES", "comparison_figures", "paper_figures", "plot_signal"]
