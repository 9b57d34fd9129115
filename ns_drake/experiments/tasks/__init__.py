"""Task trajectories of the experiments as Drake ``PiecewisePolynomial``s.

What: the reference signals that the controllers track (Wilhelm et al. 2019, section
"Experiments"):

* contact task (Table 1): a logo traced with two position-controlled translations on the
  tibia plateau, built from quintic ("pentic") rest-to-rest splines that pause at every
  corner with a referenced maximum velocity of 20 mm/s (10 mm/s in the slower repetition),
  while the normal compression force is modulated continuously between 10 and 50 N along the
  edges (in the null space of the position task);
* knee flexion (Tables 2-3): a 1-D flexion rotation 0 -> 11.5 deg -> 0 with a maximum rate of
  2.75 deg/s, and a 3-D force target whose components vary between 10 and 30 N.

Why ``PiecewisePolynomial``: a ``TrajectorySource`` serves the value and, through
``.derivative()``, the exact feedforward rates (x_dot_d, f_dot_d) that the velocity-level
control laws use (eq. 5 and eq. 19). Every trajectory here is built exactly from per-segment
``pydrake.polynomial.Polynomial``s (no fitting), so bounds such as "peak speed equals v_max"
or "force stays in [f_min, f_max]" hold to round-off, and every trajectory is C2 (value, rate
and acceleration continuous), so the feedforward has no jumps.

Drake conventions relied on (checked against drake 1.51.1): each segment polynomial is in the
local time ``t - start_time(segment)``, and ``value(t)`` clamps ``t`` to
``[start_time(), end_time()]``, so every trajectory here ends with a constant segment whose
derivatives are zero: evaluating it after its end gives a resting reference.
"""

from ns_drake.experiments.tasks.contact_task import (
    LOGO_WAYPOINTS_M,
    logo_force_profile,
    make_contact_task,
)
from ns_drake.experiments.tasks.knee_task import (
    flexion_trajectory,
    knee_force_profile,
    make_knee_task,
)
from ns_drake.experiments.tasks.quintic import (
    QUINTIC_PEAK_RATE,
    quintic_blend,
    quintic_coefficients,
    quintic_polynomial,
)
from ns_drake.experiments.tasks.trajectories import (
    TaskTrajectories,
    path_arclength,
    polyline_length,
    quintic_path,
    stack_rows,
)

__all__ = [
    "LOGO_WAYPOINTS_M",
    "QUINTIC_PEAK_RATE",
    "TaskTrajectories",
    "flexion_trajectory",
    "knee_force_profile",
    "logo_force_profile",
    "make_contact_task",
    "make_knee_task",
    "path_arclength",
    "polyline_length",
    "quintic_blend",
    "quintic_coefficients",
    "quintic_path",
    "quintic_polynomial",
    "stack_rows",
]
