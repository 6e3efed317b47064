"""The numerical pieces every solver loop of mascot is built from.

- ``tableaux``: the explicit Runge-Kutta methods (Dormand-Prince 5(4) as ``scipy.integrate.RK45``
  and 8(5,3) as ``DOP853``), each with its error estimate and interpolant.
- ``step``: one trial step over a contiguous block of states (stage sums, error norm) and the
  retries of the step-size control until one passes; the layout of the resumable solver state.
- ``control``: the starting step, the smallest step, and the factors of SciPy's (I) and Hairer's
  stabilised (PI) step-size control.
- ``dense``: the dense output (cubic Hermite, RK45's and DOP853's interpolants) onto the output
  grid and for the followers that read a neighbour solved apart.

The functions that reach the closed loop (``evaluate``) are copied into each generated plant
module, once per kind of loop (``mascot.simulation._plant``); the others are compiled once.
"""
