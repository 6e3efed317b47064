"""Comparing schemes on Case 2 (Figures 17-18).

Scheme 1 against the reconstructed Scheme 2 of Shahvali and Shojaei (2015) and two fixed-gain
baselines that assume a control direction, through the same simulator and metrics, at the
command's default rtol 1e-6 with its 300,000-step cap.
"""

from pathlib import Path

import mascot

schemes = ("scheme1", "scheme2", "fixed+", "fixed-")
capped = mascot.SolverOptions(max_steps=300_000)  # as `mascot compare`: a stiffening scheme stops, inconclusive
mascot.compare("case2", schemes, Path("."), solver=capped, progress=False)
print(Path("comparison.md").read_text())
