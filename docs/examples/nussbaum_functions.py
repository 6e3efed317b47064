"""Nussbaum functions.

Definition 1 of the paper: N is a Nussbaum function when the running mean (1/s) int_0^s N(k) dk
has limsup +inf and liminf -inf. The four shipped functions and their running means, computed
from their own `value_and_derivative`.
"""

import matplotlib.pyplot as plt
import numpy as np
from scipy.integrate import cumulative_trapezoid

import mascot

s = np.linspace(1e-6, 40.0, 40_001)
fig, axes = plt.subplots(1, 3, figsize=(14, 3.8))
for key in ("kappa2cos", "kappa2sin", "kappacossqrt", "expcos"):
    n = mascot.nussbaum(key)
    span = s if key != "expcos" else s[s <= 5.0]  # exp(k^2) overflows a float64 past k = 26
    value, _ = n.value_and_derivative(span)
    mean = cumulative_trapezoid(value, span, initial=0.0) / span
    print(f"{key:>13}: N = {n.formula:<16} running mean from {mean.min():.3g} to {mean.max():.3g} on [0, {span[-1]:g}]")
    if key == "expcos":  # grows too fast to share an axis: its own panel, symmetric log scale
        axes[2].plot(span, mean, color="C3", label=n.formula)
        axes[2].set_yscale("symlog", linthresh=1.0)
        continue
    scale = np.abs(value).max()
    axes[0].plot(span, value / scale, label=f"{n.formula} (/ {scale:.3g})")
    axes[1].plot(span, mean / np.abs(mean).max(), label=n.formula)
axes[0].set(xlabel="κ", ylabel="N(κ), scaled", title="N(κ)")
axes[1].set(xlabel="s", ylabel="(1/s) ∫₀ˢ N(κ) dκ, scaled", title="Running mean: swings both ways, growing")
axes[2].set(xlabel="s", ylabel="(1/s) ∫₀ˢ N(κ) dκ (symlog)", title="exp(κ²) cos(πκ/2): the same, faster")
for ax in axes:
    ax.axhline(0.0, color="k", lw=0.5)
    ax.legend(fontsize=8)
fig.tight_layout()
fig.savefig("nussbaum.png", dpi=110)
