"""The knee flexion task of Tables 2-3: flexion 0 -> 11.5 deg -> 0 at up to 2.75 deg/s and a
3-D force target whose components vary between 10 and 30 N.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from pydrake.polynomial import Polynomial
from pydrake.trajectories import PiecewisePolynomial

from ns_drake.experiments.tasks.quintic import quintic_polynomial
from ns_drake.experiments.tasks.trajectories import TaskTrajectories, quintic_path, stack_rows


def flexion_trajectory(
    max_deg: float = 11.5,
    rate_deg_s: float = 2.75,
    pause_s: float = 1.0,
    cycles: int = 1,
    t_start: float = 1.0,
) -> PiecewisePolynomial:
    """Knee flexion angle 0 -> max_deg -> 0 (``cycles`` times), radians, 1x1.

    The paper's position task of the multi-force experiment: "a one-dimensional rotation along
    the knee's flexion-axis from 0 deg to 11.5 deg" with "maximum angular velocity ... 2.75
    deg/s". Each stroke is a quintic (``quintic_path`` in 1-D) whose peak rate is exactly
    ``rate_deg_s`` (stroke time 1.875 * 11.5 / 2.75 = 7.84 s), with a pause of ``pause_s`` at
    0 deg, at the peak and at the end.
    """
    if cycles < 1:
        raise ValueError(f"cycles must be >= 1, got {cycles}")
    if not max_deg > 0.0:
        raise ValueError(f"max_deg must be positive, got {max_deg}")
    angles = [0.0] + [math.radians(max_deg), 0.0] * cycles
    return quintic_path(np.array(angles)[:, None], math.radians(rate_deg_s), pause_s, t_start)


def knee_force_profile(
    duration: float,
    f_min: float = 10.0,
    f_max: float = 30.0,
    periods_s: Sequence[float] = (6.0, 8.0, 10.0),
    delays_s: Sequence[float] = (0.0, 1.5, 0.75),
    start_high: Sequence[bool] = (False, True, False),
    f_start: float | Sequence[float] = 10.0,
    t_start: float = 1.0,
    signs: Sequence[float] = (1.0, 1.0, 1.0),
) -> PiecewisePolynomial:
    """3-D force target of the knee experiment, components modulated in [f_min, f_max] (3x1).

    The paper modulates "the force components' magnitudes ... in a range from 10 to 30 N".
    Shape of component i (all C2, exact):

    * lead-in ``[0, t_start]``: quintic ramp from ``f_start[i]`` to the first level, which is
      ``f_max`` if ``start_high[i]`` else ``f_min``;
    * a hold of ``delays_s[i]`` at that level (de-phases the axes);
    * then alternating quintic rest-to-rest transitions f_min <-> f_max, each lasting
      ``periods_s[i] / 2`` (a smooth wave of period ``periods_s[i]``, peak rate
      1.875 (f_max - f_min) / (periods_s[i] / 2)), as long as a whole transition fits before
      ``duration``; the last level is then held to ``duration``.

    Different periods and phases make the three components vary independently. Magnitudes are
    multiplied by ``signs[i]`` (+1 or -1) to give the direction of each component, e.g. of the
    force the femur exerts on the tibia in the controller's task frame.
    """
    if not 0.0 <= f_min < f_max:
        raise ValueError(f"need 0 <= f_min < f_max, got f_min={f_min}, f_max={f_max}")
    if not t_start > 0.0 or not duration > t_start:
        raise ValueError(f"need 0 < t_start < duration, got t_start={t_start}, {duration=}")
    fs = np.broadcast_to(np.asarray(f_start, dtype=float), (3,))
    for name, seq in (("periods_s", periods_s), ("delays_s", delays_s), ("signs", signs)):
        if len(seq) != 3:
            raise ValueError(f"{name} needs 3 entries, got {len(seq)}")
    if len(start_high) != 3:
        raise ValueError(f"start_high needs 3 entries, got {len(start_high)}")
    if any(p <= 0.0 for p in periods_s) or any(d < 0.0 for d in delays_s):
        raise ValueError(f"need periods_s > 0 and delays_s >= 0, got {periods_s}, {delays_s}")
    if any(abs(abs(s) - 1.0) > 0.0 for s in signs):
        raise ValueError(f"signs must be +1 or -1, got {signs}")

    rows = []
    for i in range(3):
        s = float(signs[i])
        level = f_max if start_high[i] else f_min
        polys = [quintic_polynomial(s * fs[i], s * level, t_start)]
        times = [0.0, t_start]
        if delays_s[i] > 0.0:
            polys.append(Polynomial(s * level))
            times.append(min(duration, t_start + delays_s[i]))
        half = 0.5 * float(periods_s[i])
        while times[-1] + half <= duration:
            other = f_min if level == f_max else f_max
            polys.append(quintic_polynomial(s * level, s * other, half))
            times.append(times[-1] + half)
            level = other
        if times[-1] < duration:
            polys.append(Polynomial(s * level))
            times.append(duration)
        rows.append(PiecewisePolynomial(polys, times))
    return stack_rows(rows, duration)


def make_knee_task(
    max_deg: float = 11.5,
    rate_deg_s: float = 2.75,
    pause_s: float = 1.0,
    cycles: int = 1,
    t_start: float = 1.0,
    settle_s: float = 1.0,
    f_min: float = 10.0,
    f_max: float = 30.0,
    f_start: float | Sequence[float] = 10.0,
    periods_s: Sequence[float] = (6.0, 8.0, 10.0),
    signs: Sequence[float] = (1.0, 1.0, 1.0),
) -> TaskTrajectories:
    """The knee flexion task of Tables 2-3: flexion 0 -> 11.5 deg -> 0 and a 3-D force.

    Flexion and force modulation both start at ``t_start``; the force ramps in from
    ``f_start`` over ``[0, t_start]``. The measured window is the flexion's time range.
    """
    flexion = flexion_trajectory(max_deg, rate_deg_s, pause_s, cycles, t_start)
    duration = flexion.end_time() + settle_s
    force = knee_force_profile(
        duration,
        f_min=f_min,
        f_max=f_max,
        periods_s=periods_s,
        f_start=f_start,
        t_start=t_start,
        signs=signs,
    )
    return TaskTrajectories.over_position("knee", flexion, force, settle_s)
