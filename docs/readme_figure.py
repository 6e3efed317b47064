"""Write the README's figure, docs/assets/case1-errors.png: `python docs/readme_figure.py`.

The README is read where nothing is built (a repository page), so its one figure is a file; this
script is how it was made (the docs site computes all of its figures when it builds).
"""

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

import mascot  # noqa: E402
from mascot.plotting import plot_signal  # noqa: E402

result = mascot.simulate(
    mascot.case1(), mascot.paper_controller(), t1=30.0, solver=mascot.SolverOptions(rtol=1e-8, atol=1e-11)
)
fig, ax = plt.subplots(figsize=(7, 3.2))
plot_signal(result, "dx", ax, title="Case 1: tracking errors x_i − x_d (the paper's Figure 4)")
fig.tight_layout()
fig.savefig(Path(__file__).parent / "assets" / "case1-errors.png", dpi=90)
