"""The quintic rest-to-rest blend every ns_drake trajectory is made of, written once.

s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5 on tau in [0, 1]: s(0) = 0, s(1) = 1, and its rate
and acceleration vanish at both ends, so segments joined end to end are C2 and the
feedforward rates of the velocity-level laws (eq. 5, eq. 19) have no jumps.
"""

from __future__ import annotations

import numpy as np
from pydrake.polynomial import Polynomial

# Peak of ds/dtau: s' = 30 tau^2 (1 - tau)^2 is largest at tau = 1/2, where it is 30/16. A
# segment of length L and duration T therefore peaks at 1.875 L / T, which fixes
# T = 1.875 L / v_max.
QUINTIC_PEAK_RATE = 1.875


def quintic_coefficients(start: float, delta: float, T: float) -> np.ndarray:
    """Coefficients (in local time t, ascending) of start + delta * s(t / T)."""
    return np.array(
        [start, 0.0, 0.0, 10.0 * delta / T**3, -15.0 * delta / T**4, 6.0 * delta / T**5]
    )


def quintic_polynomial(start: float, end: float, T: float) -> Polynomial:
    """start -> end over T in local time; a constant if start == end."""
    if end == start:
        return Polynomial(float(start))
    return Polynomial(quintic_coefficients(start, end - start, T))


def quintic_blend(tau: float) -> tuple[float, float]:
    """s(tau) and ds/dtau for tau clamped to [0, 1] (for a blend computed on line)."""
    tau = min(max(tau, 0.0), 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2), 30.0 * tau**2 * (1.0 - tau) ** 2
