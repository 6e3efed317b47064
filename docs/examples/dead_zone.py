"""The dead-zone and its decomposition.

Eq. (2): uF = omega (u - b_r) above b_r, 0 in between, omega (u + b_l) below -b_l; eq. (3)-(4)
write it as uF = omega u + phi(t) with |phi| <= omega max(b_r, b_l). Case 1's omega = 1.5,
b_r = 0.3, b_l = 0.1.
"""

import matplotlib.pyplot as plt
import numpy as np

import mascot

dead_zone = mascot.DeadZone(omega=1.5, b_right=0.3, b_left=0.1)
u = np.linspace(-1.0, 1.0, 2001)
linear, phi = dead_zone.decomposition(u)
uF = linear + phi
print("uF at u = -0.2, 0, 0.2, 0.5:", np.interp([-0.2, 0.0, 0.2, 0.5], u, uF).round(4))
print(f"largest |phi| = {np.abs(phi).max():.3g} (omega max(b_r, b_l) = {1.5 * 0.3:.3g})")
fig, ax = plt.subplots(figsize=(6, 3.8))
ax.plot(u, uF, label="uF (eq. 2)")
ax.plot(u, linear, "--", label="ω u")
ax.plot(u, phi, ":", label="φ = uF − ω u (eq. 3-4)")
ax.set(xlabel="u", title="Dead-zone ω = 1.5, b_r = 0.3, b_l = 0.1")
ax.axhline(0.0, color="k", lw=0.5)
ax.legend()
fig.tight_layout()
fig.savefig("dead-zone.png", dpi=110)
