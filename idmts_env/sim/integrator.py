"""The one time-integration scheme of the package: a ballistic update with speed kept >= 0.

x(t+dt) = x + v dt + acc dt^2 / 2, v(t+dt) = v + acc dt; a vehicle that would stop inside the
step stops at the exact stopping point x - v^2 / (2 acc) (Treiber & Kesting 2013, ch. 10).
The acceleration over [t_k, t_k+1] is evaluated from the states at t_k.
"""

from __future__ import annotations

import numba as nb


@nb.njit(cache=True, inline="always", error_model="numpy")
def ballistic(x, v, acc, dt):  # pragma: no cover - compiled
    """Advance one vehicle by ``dt`` at constant ``acc``.

    Parameters
    ----------
    x : float
        Position (m).
    v : float
        Speed (m/s), >= 0.
    acc : float
        Acceleration over the step (m/s2).
    dt : float
        Step (s).

    Returns
    -------
    tuple of float
        Position (m) and speed (m/s) after the step.
    """
    v_new = v + acc * dt
    if v_new < 0.0:
        return x + v * v / (2.0 * max(-acc, 1e-12)), 0.0
    return x + v * dt + 0.5 * acc * dt * dt, v_new
