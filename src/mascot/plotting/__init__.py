"""Figures drawn from simulation results."""

from .figures import PAPER_FIGURES, paper_figures, plot_signal

__all__ = ["PAPER_FIGURES", "paper_figures", "plot_signal"]
