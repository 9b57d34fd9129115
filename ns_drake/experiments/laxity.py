"""Knee laxity tests (issue #10): drawer, shift and compression at set flexion angles.

Robotic knee rigs measure laxity by holding the flexion angle and applying a force ramp
along one anatomical axis while the other force components are held near zero; the
tibio-femoral translation against the applied force is the laxity curve. Here the RX90B
does that with the multi-force null-space controller of the knee experiment
(ns_drake.knee_experiment): the three rotations are the position task (flexion follows
the protocol, varus-valgus and internal-external rotation are held), the three force
axes are the null-space task.

Conventions (tibia fixed, femur on the robot, everything in the tibia's knee frame K:
x anterior, y medial, z proximal):

* A test axis is named after the motion of the TIBIA relative to the femur, as in the
  clinic: "anterior" (anterior drawer, Lachman at 20-30 deg), "posterior" (posterior
  drawer), "medial" / "lateral" (shift), "compression" (the tibia pushed into the femur).
  Its unit vector u in K is ``AXES[name].tibia_direction``.
* With the tibia fixed, the tibia moving along u relative to the femur is the femur
  moving along -u, so the robot pushes the FEMUR along -u: an anterior tibial load of
  P newtons is the femur pushed POSTERIOR with P, i.e. a force of the femur on the tibia
  of -P x. The controller's force axis for the test is therefore the push direction
  d = -u with the target +P (positive). A positive target matters: the controller
  treats an axis whose filtered force is below ``controller.contact_threshold_n`` as not
  in contact (integral frozen, speed capped), which a negative target would always be.
* Translation (``translation_mm``) is the tibial translation relative to the femur along
  u: minus the femur's knee-centre displacement in K along u, measured from its value at
  the start of the ramp. Anterior drawer, medial shift, ... are positive.
* "Other forces held at zero": the two shear axes that are not tested are held at 0 N
  and the compression axis at a compressive preload (``task.force_min_n``, 20 N; real
  rigs use 10-50 N so that the condyles stay seated). With ``task.force_min_n = 0`` the
  robot applies no net force but the test's, the pure zero version (the ligaments'
  pretension then carries the joint's contact force).

The protocol is one TaskTrajectories per test axis: a lead-in at 0 deg, then for each
flexion angle a quintic flexion move (peak ``task.flexion_rate_deg_s``), a settling hold
(``task.pause_s``) in which the knee finds its neutral position (zero shear: the
ligaments' pretensions are not balanced at the nominal pose, so the femur moves a few
mm), a quintic ramp 0 -> load (``task.force_max_n``), a hold at the peak and a ramp back
to 0. One simulation per test axis keeps every force target of that run non-negative
(see above); the angles run in sequence inside it. ``LaxityLoadLimiter`` is the rig's
displacement limit: it takes the load back once the tibia has moved too far.

Controller settings of the laxity scenarios (ns_drake/scenarios/default.yaml), and why:

* ``contact_threshold_n: 0.5``. ``force_demand`` fades out an axis whose desired AND
  measured force are both below the threshold (eq. 25), and the constraint axes'
  desired force is exactly zero. With the knee experiment's 2 N they would not act
  until ~1-2 N of shear had built up, a dead band the size of the RMS a rig reports; at
  0.5 N (a few sensor noise levels, 0.15 N) the dead band is ~0.25 N.
* ``integral_limit_ns: 0`` (no integral). ``force_demand`` integrates an axis's error
  only while its filtered force is at or above the threshold. On an axis held at 0 N
  the error there is always negative, so the integral can only wind one way; once the
  force dips below the threshold it freezes and holds the axis at an offset (measured:
  -5 N on the medial axis for the whole test, 6-8 N RMS). Without it the law is
  v = (fdot_d + (2 d / T) df) / c per axis, a velocity proportional to the force error,
  which has no steady-state error on any static stiffness (the velocity integrates) and
  a ramp lag of about fdot_d T c / (2 d k) on an axis of stiffness k.
* ``c: 10 kN/m, d: 1, T: 0.1 s, force_filter_s: 0.01``. Laxity is soft: the measured
  tangent stiffness is 5-15 N/mm (= kN/m) for the ACL-deficient drawer and 40-85 N/mm
  for the intact knee at 100 N, far below the paper's 250 kN/m, which would leave the
  soft axes 25-50x too slow. Without the integral only 2 d / (T c) = 2 mm/(N s) counts:
  on the soft drawer (k ~ 10 kN/m) the force time constant is c T / (2 d k) ~ 50 ms, and
  on the stiff compression axis (~600 N/mm measured through the arm's servo) the loop
  still settles (its start-up transient rings for ~0.3 s, so there is no margin for
  much more gain: c = 5 kN/m lowered the intact drawer's constraint RMS from 0.95 to
  0.51 N but raised its load error from 1.1 to 1.7 N). The 10 ms force filter keeps the
  lag inside the loop small.
* ``environment.friction: 0.02``: cartilage with synovial fluid has mu ~0.002-0.02;
  the PLA replica's 0.3 with ~80 N of joint contact force (preload plus ligament
  pretension) held the first ~40 N of the drawer by stiction.
* ``environment.position_m: [0.70, 0, 0.35]``: at the knee experiment's 0.55 m the
  RX90B's elbow (J3) comes within 1 deg of its limit at 60 deg flexion with the femur
  ~12 mm posterior; at 0.70 m the margin is ~20 deg.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field

import numpy as np
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform
from pydrake.polynomial import Polynomial
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Demultiplexer, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from ns_drake.config.scenario import Scenario
from ns_drake.control.null_space import NullSpaceController, NullSpaceGains
from ns_drake.experiments.knee import (
    FORCE_AXIS_NAMES,
    KNEE_FORCE_DIRECTIONS,
    KNEE_POSITION_AXES,
    KneeDiagram,
    femur_motion_in_task_frame,
    task_frame,
)
from ns_drake.experiments.tasks import QUINTIC_PEAK_RATE, TaskTrajectories
from ns_drake.experiments.wiring import (
    LOG_PERIOD_S,
    add_pose_reference,
    add_safety_monitor,
    add_standard_logs,
    connect_controller,
)
from ns_drake.geometry.knee import FLEXION_AXIS_IN_KNEE_FRAME
from ns_drake.sim import runner
from ns_drake.station.kinematics import solve_ik
from ns_drake.station.station import LIGAMENT_NAMES, make_station

__all__ = [
    "AXES",
    "LaxityAxis",
    "LaxityProtocol",
    "LaxityWindow",
    "LaxityLoadLimiter",
    "LaxityDiagram",
    "LaxityJob",
    "protocol_from_scenario",
    "protocol_from_dict",
    "make_laxity_task",
    "laxity_force_directions",
    "axis_labels",
    "build_laxity_diagram",
    "evaluate_laxity",
    "run_laxity",
    "run_job",
]


@dataclass(frozen=True)
class LaxityAxis:
    """One test axis: which of the controller's three force slots it drives, the
    direction u in K in which the TIBIA moves relative to the femur under its load, and
    how far it may go from the nominal pose before the condyles leave the plateau."""

    name: str
    index: int  # 0 anterior-posterior, 1 medial-lateral, 2 compression (FORCE_AXIS_NAMES)
    tibia_direction: tuple[float, float, float]
    excursion_limit_mm: float


# Excursion limits from this replica's plateau (knee_geometry): along x the condyles
# leave it ~23 mm posterior of the nominal pose (measured at 60 deg); along y a
# condyle's contact point reaches the rolled edge after a 14 mm shift (compartment
# centres at +-22 mm, edges rolling from +-36 mm). Measured without the ML limit: the
# ACL-deficient knee at 30 deg snapped from 17 to 31 mm medial (the lateral condyle off
# the edge) and stayed dislocated. Compression moves the tibia < 1 mm.
AXES: dict[str, LaxityAxis] = {
    a.name: a
    for a in (
        LaxityAxis("anterior", 0, (1.0, 0.0, 0.0), 18.0),
        LaxityAxis("posterior", 0, (-1.0, 0.0, 0.0), 18.0),
        LaxityAxis("medial", 1, (0.0, 1.0, 0.0), 12.0),
        LaxityAxis("lateral", 1, (0.0, -1.0, 0.0), 12.0),
        LaxityAxis("compression", 2, (0.0, 0.0, 1.0), 5.0),
    )
}

# Curve samples stored in metrics.json: fractions of the peak load on the loading branch.
_CURVE_FRACTIONS = np.linspace(0.0, 1.0, 11)
# Part of the loading branch over which the stiffness at the peak is fitted (top 20 %).
_STIFFNESS_FRACTION = 0.8


@dataclass(frozen=True)
class LaxityProtocol:
    """One laxity run: a test axis at a sequence of flexion angles.

    Attributes:
        axis: a key of ``AXES``.
        angles_deg: flexion angles, in the order they are visited (0-60 deg, the range
            ns_drake.knee_geometry's contact and ligament geometry is made for).
        load_n: peak load of the ramp on the test axis [N] (for "compression": on top of
            the preload).
        preload_n: compressive preload held on the compression axis [N] (0 = none).
        ramp_s: duration of each quintic ramp 0 -> load and load -> 0 [s]; its peak rate
            is 1.875 load / ramp_s.
        hold_s: hold at the peak load [s] (the translation at the peak is its mean).
        settle_s: hold at each angle before the ramp, the knee settling into its neutral
            position under the preload [s].
        lead_in_s: hold at 0 deg at the start: contact and preload are established [s].
        flexion_rate_deg_s: peak rate of the quintic flexion moves [deg/s].
        tail_s: simulated time after the last segment [s].
        translation_limit_mm: the rig's displacement limit: once the tibia has moved
            this far along the test axis since the start of a ramp, the load is taken
            back to zero at the ramp's rate (``LaxityLoadLimiter``) and the entry is
            marked ``limited`` (0 = no limit). Without it an ACL-deficient knee in
            flexion, which this model restrains only by a slack MCL (no menisci, no
            capsule), slides the condyles off the back of the plateau.
        excursion_limit_mm: the same, on the tibia's translation along the test axis
            from the nominal pose (K's origin) rather than from the start of the ramp:
            at 60 deg the ACL-deficient knee's neutral position is already ~12 mm
            anterior and the condyles leave the plateau at ~23 mm (0 = no limit, None =
            the axis's ``AXES[axis].excursion_limit_mm``).
    """

    axis: str = "anterior"
    angles_deg: tuple[float, ...] = (0.0, 30.0, 60.0)
    load_n: float = 100.0
    preload_n: float = 20.0
    ramp_s: float = 4.0
    hold_s: float = 0.5
    settle_s: float = 1.5
    lead_in_s: float = 1.5
    flexion_rate_deg_s: float = 10.0
    tail_s: float = 0.2
    translation_limit_mm: float = 15.0
    excursion_limit_mm: float | None = None

    def __post_init__(self) -> None:
        if self.axis not in AXES:
            raise ValueError(f"axis {self.axis!r}: one of {', '.join(AXES)}")
        if not self.angles_deg:
            raise ValueError("angles_deg: at least one flexion angle")
        if any(not 0.0 <= a <= 60.0 for a in self.angles_deg):
            raise ValueError(f"angles_deg {self.angles_deg}: each in [0, 60] deg")
        for name in ("load_n", "ramp_s", "flexion_rate_deg_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in (
            "preload_n",
            "hold_s",
            "settle_s",
            "lead_in_s",
            "tail_s",
            "translation_limit_mm",
            "excursion_limit",
        ):
            if not getattr(self, name) >= 0.0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")

    @property
    def excursion_limit(self) -> float:
        """The excursion limit in effect [mm] (the axis's own unless one is given)."""
        if self.excursion_limit_mm is None:
            return AXES[self.axis].excursion_limit_mm
        return self.excursion_limit_mm


def protocol_from_scenario(scenario: Scenario, axis: str, **overrides) -> LaxityProtocol:
    """The protocol the scenario's task section describes, for one test axis.

    ``task.force_max_n`` is the peak load, ``task.force_min_n`` the compressive preload,
    ``task.pause_s`` the settling hold, ``task.lead_in_s`` the lead-in and
    ``task.flexion_rate_deg_s`` the flexion rate; the rest (angles, ramp time, ...) come
    from ``overrides`` or the LaxityProtocol defaults.
    """
    t = scenario.task
    values = dict(
        axis=axis,
        load_n=t.force_max_n,
        preload_n=t.force_min_n,
        settle_s=t.pause_s,
        lead_in_s=t.lead_in_s,
        flexion_rate_deg_s=t.flexion_rate_deg_s,
    )
    values.update(overrides)
    if "angles_deg" in values:
        values["angles_deg"] = tuple(float(a) for a in values["angles_deg"])
    return LaxityProtocol(**values)


def protocol_from_dict(data: dict) -> LaxityProtocol:
    """The inverse of ``dataclasses.asdict`` (as stored in metrics.json)."""
    return LaxityProtocol(**{**data, "angles_deg": tuple(data["angles_deg"])})


@dataclass(frozen=True)
class LaxityWindow:
    """Times [s] of one angle's test inside the protocol."""

    flexion_deg: float
    t_ramp_start: float  # end of the settling hold, start of the loading ramp
    t_peak_start: float  # load reached
    t_peak_end: float  # end of the hold at the peak
    t_ramp_end: float  # end of the unloading ramp


# --------------------------------------------------------------------------- the task


def _quintic(start: float, end: float, duration: float) -> Polynomial:
    """start -> end over ``duration`` in local time, zero rate and acceleration at both
    ends (10 s^3 - 15 s^4 + 6 s^5); a constant if start == end."""
    delta = end - start
    if delta == 0.0:
        return Polynomial(float(start))
    T = duration
    return Polynomial(
        np.array([start, 0.0, 0.0, 10.0 * delta / T**3, -15.0 * delta / T**4, 6.0 * delta / T**5])
    )


def _base_forces(protocol: LaxityProtocol) -> np.ndarray:
    """Targets of the three force slots with no test load: shear 0, compression preload."""
    f = np.zeros(3)
    f[2] = protocol.preload_n
    return f


def make_laxity_task(protocol: LaxityProtocol) -> tuple[TaskTrajectories, list[LaxityWindow]]:
    """The flexion (1x1, rad) and force (3x1, N) references of one protocol.

    Force slot order follows ``laxity_force_directions``: slot ``AXES[axis].index`` is
    the test axis (push direction -u, target 0 -> load -> 0, plus the preload if it is
    the compression slot), the other two hold 0 N (shear) or the preload (compression).
    All segments are quintic rest-to-rest (C2), so the feedforward rates are continuous.
    """
    axis = AXES[protocol.axis]
    base = _base_forces(protocol)
    peak = base.copy()
    peak[axis.index] += protocol.load_n
    # Segments as (duration, flexion start, flexion end, forces start, forces end).
    segments: list[tuple[float, float, float, np.ndarray, np.ndarray]] = []
    t = 0.0
    windows: list[LaxityWindow] = []

    def add(duration: float, a0: float, a1: float, f0: np.ndarray, f1: np.ndarray) -> None:
        nonlocal t
        if duration > 0.0:
            segments.append((duration, a0, a1, f0, f1))
            t += duration

    angle = 0.0
    add(protocol.lead_in_s, 0.0, 0.0, base, base)
    for target_deg in protocol.angles_deg:
        target = math.radians(target_deg)
        if target != angle:
            rate = math.radians(protocol.flexion_rate_deg_s)
            add(QUINTIC_PEAK_RATE * abs(target - angle) / rate, angle, target, base, base)
            angle = target
        add(protocol.settle_s, angle, angle, base, base)
        t_ramp = t
        add(protocol.ramp_s, angle, angle, base, peak)
        t_peak = t
        add(protocol.hold_s, angle, angle, peak, peak)
        t_peak_end = t
        add(protocol.ramp_s, angle, angle, peak, base)
        windows.append(LaxityWindow(target_deg, t_ramp, t_peak, t_peak_end, t))
    add(protocol.tail_s, angle, angle, base, base)

    breaks = [0.0]
    flexion, force = [], []
    for duration, a0, a1, f0, f1 in segments:
        breaks.append(breaks[-1] + duration)
        flexion.append(np.array([[_quintic(a0, a1, duration)]], dtype=object))
        force.append(np.array([[_quintic(f0[i], f1[i], duration)] for i in range(3)], dtype=object))
    task = TaskTrajectories(
        name="knee_laxity",
        position=PiecewisePolynomial(flexion, breaks),
        force=PiecewisePolynomial(force, breaks),
        duration_s=breaks[-1],
        t_task_start_s=windows[0].t_ramp_start,
        t_task_end_s=windows[-1].t_ramp_end,
    )
    return task, windows


def laxity_force_directions(axis: str) -> np.ndarray:
    """The controller's three push directions (rows, in K) for a test axis.

    The knee experiment's axes (femur on tibia: anterior +x, medial +y, compression -z),
    with the test axis's slot replaced by -u, the push that loads the tibia along u.
    """
    a = AXES[axis]
    D = np.array(KNEE_FORCE_DIRECTIONS, dtype=float)
    D[a.index] = -np.asarray(a.tibia_direction, dtype=float)
    return D


def axis_labels(axis: str) -> list[str]:
    """Names of the three force slots of a test axis's run (the test axis by name)."""
    labels = list(FORCE_AXIS_NAMES)
    labels[AXES[axis].index] = axis
    return labels


# --------------------------------------------------------------------------- the limiter

# Discrete state of LaxityLoadLimiter: window being tested (-1 none), tripped flag, trip
# time, load target at the trip, tibial translation at the start of the ramp [m].
_WINDOW, _TRIPPED, _T_TRIP, _F_TRIP, _REF = range(5)


class LaxityLoadLimiter(LeafSystem):
    """The rig's displacement limit between the force reference and the controller.

    .. pydrake_system::

        name: LaxityLoadLimiter
        input_ports:
        - reference
        - diagnostics
        output_ports:
        - limited

    ``reference`` is a TrajectorySource's [f; fdot] (one value per force axis each),
    ``diagnostics`` the controller's diagnostics vector, whose ``task_error`` position
    part is minus the TCP (the femur's knee centre) in K, since the laxity pose
    reference leaves its position rows at zero. ``limited`` is [f; fdot] again: the
    reference, except that once the tibia has moved ``translation_limit_mm`` along the
    test axis since the start of a window's ramp, or ``excursion_limit_mm`` from the
    nominal pose, the test axis's target goes back to its base value by a quintic at
    the protocol's ramp rate and stays there until the window ends. It never exceeds
    the reference (an unloading ramp already under way wins). A limit cannot undo a
    snap-through that is faster than the loop (hence the per-axis excursion limits).

    The trip is detected in a periodic update (state); the output is computed from the
    state, the time and the reference only, so the feedback through ``diagnostics``
    has no direct feedthrough.
    """

    def __init__(
        self,
        *,
        protocol: LaxityProtocol,
        windows: Sequence[LaxityWindow],
        diagnostics_layout: dict,
        period_s: float = 1e-3,
    ) -> None:
        """
        Args:
            protocol: the run's protocol (test axis, load, base values, ramp time, limit).
            windows: the protocol's test windows (``make_laxity_task``).
            diagnostics_layout: the controller's ``diagnostics_layout()``.
            period_s: sampling period of the limit check [s].
        """
        super().__init__()
        axis = AXES[protocol.axis]
        self._slot = axis.index
        self._u = np.asarray(axis.tibia_direction, dtype=float)
        self._base = float(_base_forces(protocol)[axis.index])
        self._rate_s_per_n = protocol.ramp_s / protocol.load_n
        # A limit of 0 means none.
        self._limit_m = 1e-3 * (protocol.translation_limit_mm or np.inf)
        self._excursion_m = 1e-3 * (protocol.excursion_limit or np.inf)
        self._spans = [(w.t_ramp_start, w.t_ramp_end) for w in windows]
        self._error = diagnostics_layout["task_error"]
        m = 3
        self._m = m
        self._reference = self.DeclareVectorInputPort("reference", 2 * m)
        self._diagnostics = self.DeclareVectorInputPort("diagnostics", diagnostics_layout["size"])
        self._state = self.DeclareDiscreteState(np.array([-1.0, 0.0, 0.0, 0.0, 0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort(
            "limited",
            2 * m,
            self._calc,
            prerequisites_of_calc={
                self.time_ticket(),
                self.xd_ticket(),
                self.input_port_ticket(self._reference.get_index()),
            },
        )

    def _window_at(self, t: float) -> int:
        for i, (t0, t1) in enumerate(self._spans):
            if t0 <= t <= t1:
                return i
        return -1

    def _tibia_translation(self, context) -> float:
        """Tibia relative to the femur along u [m]: task_error[3:] is minus the femur."""
        e = self._diagnostics.Eval(context)[self._error]
        return float(e[3:6] @ self._u)

    def _update(self, context, state) -> None:
        s = context.get_discrete_state(self._state).get_value().copy()
        t = context.get_time()
        window = self._window_at(t)
        if window != int(s[_WINDOW]):
            # A new window (or none): re-arm and take the reference translation now, at
            # the start of the ramp, where the load is still at its base.
            s[:] = [window, 0.0, 0.0, 0.0, 0.0]
            if window >= 0:
                s[_REF] = self._tibia_translation(context)
        elif window >= 0 and s[_TRIPPED] == 0.0:
            x = self._tibia_translation(context)
            if x - s[_REF] > self._limit_m or x > self._excursion_m:
                f = self._reference.Eval(context)[self._slot]
                s[_TRIPPED], s[_T_TRIP], s[_F_TRIP] = 1.0, t, f
        state.get_mutable_vector(self._state).SetFromVector(s)

    def _calc(self, context, output) -> None:
        y = self._reference.Eval(context).copy()
        s = context.get_discrete_state(self._state).get_value()
        if s[_TRIPPED] > 0.0:
            drop = s[_F_TRIP] - self._base
            duration = max(self._rate_s_per_n * abs(drop), 1e-3)
            tau = min(max((context.get_time() - s[_T_TRIP]) / duration, 0.0), 1.0)
            # Quintic rest-to-rest from the load at the trip down to the base value.
            shape = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
            rate = 30.0 * tau**2 * (1.0 - tau) ** 2 / duration
            f, fdot = s[_F_TRIP] - drop * shape, -drop * rate
            if f < y[self._slot]:
                y[self._slot], y[self._m + self._slot] = f, fdot
        output.SetFromVector(y)

    def get_reference_input_port(self):
        return self._reference

    def get_diagnostics_input_port(self):
        return self._diagnostics


# --------------------------------------------------------------------------- the diagram


@dataclass
class LaxityDiagram:
    """A built laxity run: the knee diagram's handles plus the protocol's windows."""

    knee: KneeDiagram
    protocol: LaxityProtocol
    windows: list[LaxityWindow]
    directions: np.ndarray


def build_laxity_diagram(
    scenario: Scenario, protocol: LaxityProtocol, meshcat: Meshcat | None = None
) -> LaxityDiagram:
    """Station (knee + ligaments) + multi-force controller on the protocol's force axes.

    The same diagram as ``knee_experiment.build_knee_diagram``, except that the force
    axes are ``laxity_force_directions(protocol.axis)`` (the knee diagram's axes are
    fixed), so the test load is a positive target on its own axis.
    """
    c = scenario.controller
    if c.kind != "null_space":
        raise NotImplementedError(f"controller.kind {c.kind!r}: laxity uses null_space")
    task, windows = make_laxity_task(protocol)
    D = laxity_force_directions(protocol.axis)
    builder = DiagramBuilder()
    station = builder.AddSystem(make_station(scenario, meshcat))
    X_WK = task_frame(scenario)
    controller = builder.AddNamedSystem(
        "controller",
        NullSpaceController(
            plant=station.plant,
            robot=station.rx90b,
            tcp_frame=station.tcp_frame,
            X_WK=X_WK,
            position_axes=KNEE_POSITION_AXES,
            force_directions=D,
            gains=NullSpaceGains.from_config(c),
            priority=c.priority,
            rate_hz=c.rate_hz,
            coupling=c.force_coupling,
            max_force_n=scenario.safety.max_force_n,
            stop_ramp_s=scenario.safety.stop_ramp_s,
        ),
    )
    selection = np.zeros((6, 1))
    selection[:3, 0] = FLEXION_AXIS_IN_KNEE_FRAME
    pose = add_pose_reference(builder, task.position, selection, controller, "flexion_reference")
    # The force reference passes the rig's displacement limit on its way to the
    # controller (add_force_reference would connect the trajectory directly).
    source = builder.AddNamedSystem("force_reference", TrajectorySource(task.force, 1, True))
    limiter = builder.AddNamedSystem(
        "load_limiter",
        LaxityLoadLimiter(
            protocol=protocol, windows=windows, diagnostics_layout=controller.diagnostics_layout()
        ),
    )
    split = builder.AddNamedSystem("force_reference.split", Demultiplexer([3, 3]))
    builder.Connect(source.get_output_port(), limiter.get_reference_input_port())
    builder.Connect(controller.GetOutputPort("diagnostics"), limiter.get_diagnostics_input_port())
    builder.Connect(limiter.get_output_port(), split.get_input_port())
    builder.Connect(split.get_output_port(0), controller.GetInputPort("f_desired"))
    builder.Connect(split.get_output_port(1), controller.GetInputPort("fdot_desired"))
    connect_controller(builder, station, controller)
    monitor = add_safety_monitor(builder, station, controller, X_WK, D, scenario.safety)
    # force_desired logs what the controller is given (the limited reference).
    logs = add_standard_logs(builder, station, controller, pose, limiter)
    logs.add(builder, "ligaments", station.GetOutputPort("ligaments.state"), LOG_PERIOD_S)
    diagram = builder.Build()
    diagram.set_name("knee_laxity")
    # As the knee experiment: start at 0 deg, the femur approach_gap_m above its nominal
    # pose; the controller finds the contact and the neutral position itself.
    X_WT = X_WK.multiply(RigidTransform([0.0, 0.0, scenario.task.approach_gap_m]))
    q0 = solve_ik(
        station.plant, station.rx90b, station.tcp_frame, X_WT, station.initial_positions()
    )
    knee = KneeDiagram(
        diagram=diagram,
        station=station,
        controller=controller,
        task=task,
        X_WK=X_WK,
        q0=q0,
        logs=logs,
        monitor=monitor,
    )
    return LaxityDiagram(knee, protocol, windows, D)


# --------------------------------------------------------------------------- evaluation


def _mean_in(t: np.ndarray, x: np.ndarray, t0: float, t1: float) -> np.ndarray:
    inside = (t >= t0) & (t <= t1)
    if not np.any(inside):
        return np.full(x.shape[1:], np.nan)
    return np.mean(x[inside], axis=0)


def _curve_at_fractions(load: np.ndarray, translation: np.ndarray, peak: float):
    """Translation at fixed fractions of the peak load on a loading branch.

    The measured load is not exactly monotone (noise), so the branch is made monotone by
    its running maximum before interpolating; samples past the peak load are clipped.
    """
    if load.size < 2:
        return [math.nan] * len(_CURVE_FRACTIONS), [math.nan] * len(_CURVE_FRACTIONS)
    envelope = np.maximum.accumulate(load)
    keep = np.concatenate([[True], np.diff(envelope) > 0.0])
    levels = _CURVE_FRACTIONS * peak
    inside = levels <= envelope[-1] + 1e-9
    x = np.interp(levels, envelope[keep], translation[keep])
    x = np.where(inside, x, np.nan)
    return [float(v) for v in levels], [float(v) for v in x]


def evaluate_laxity(ld: LaxityDiagram, log: dict[str, np.ndarray], sim_time_s: float) -> list:
    """One ``laxity`` entry per angle of the protocol (see the module docstring).

    Per entry: ``flexion_deg``, ``axis``, ``load_n`` (the target load at the peak: the
    protocol's unless the displacement limit cut the ramp, ``limited``),
    ``load_measured_n`` and ``translation_mm`` at the peak (means over the hold, or at
    the limit), ``constraint_force_rms_n`` (the largest RMS deviation of the two
    constraint axes from their targets over the ramp window, with the per-axis values
    and the maximum), ``load_error_rms_n``, the tangent ``stiffness_at_load_n_per_mm``
    over the top 20 % of the load, the measured flexion, the neutral position (tibia
    relative to the femur's knee centre in K before the ramp), the ligament tensions at
    the peak, the translation left after unloading, the loading ``curve`` at 0, 10, ...
    100 % of the load, and ``complete`` (the window was simulated to its end).

    Adds ``flexion_rad``, ``knee_translation_K``, ``force_measured`` (the run's force
    slots) and ``tibia_translation_mm`` (along the test axis, from the nominal pose) to
    ``log``.
    """
    kd, p = ld.knee, ld.protocol
    axis = AXES[p.axis]
    u = np.asarray(axis.tibia_direction, dtype=float)
    t = log["state_t"]
    angle, translation = femur_motion_in_task_frame(kd, log["state"][:, :6])
    R_KW = kd.X_WK.rotation().inverse().matrix()
    f = (ld.directions @ R_KW @ log["wrench_world"][:, :3].T).T
    f_d = log["force_desired"][:, :3]
    # The tibia relative to the femur is minus the femur relative to the fixed tibia.
    tibia_mm = -1e3 * (translation @ u)
    log.update(flexion_rad=angle, knee_translation_K=translation, force_measured=f)
    log["tibia_translation_mm"] = tibia_mm
    labels = axis_labels(p.axis)
    others = [i for i in range(3) if i != axis.index]
    tensions = log["ligaments"][:, 2 * len(LIGAMENT_NAMES) :]
    lig_t = log["ligaments_t"]
    base = _base_forces(p)[axis.index]
    load = f[:, axis.index] - base
    target = f_d[:, axis.index] - base
    planned = kd.task.force.vector_values(t)[axis.index] - base
    # The limiter cut the ramp where the given target fell below the planned one.
    cut = planned - target > 1e-6 * p.load_n

    def mean(x: np.ndarray, t0: float, t1: float, times: np.ndarray = t) -> np.ndarray:
        return _mean_in(times, x if x.ndim > 1 else x[:, None], t0, t1)

    entries = []
    for w in ld.windows:
        window = (t >= w.t_ramp_start) & (t <= w.t_ramp_end)
        limited = bool(np.any(cut & window))
        if limited:
            # The peak is where the limited target was largest (the trip).
            i_peak = int(np.flatnonzero(window)[np.argmax(target[window])])
            t_peak = float(t[i_peak])
            t_hold = (t_peak - 0.01, t_peak + 0.01)
        else:
            t_peak = w.t_peak_start
            t_hold = (w.t_peak_start, w.t_peak_end)
        ref = mean(tibia_mm, w.t_ramp_start - 0.1, w.t_ramp_start)[0]
        x = tibia_mm - ref
        up = (t >= w.t_ramp_start) & (t <= t_peak)
        levels, curve_x = _curve_at_fractions(load[up], x[up], p.load_n)
        err = f[window] - f_d[window]
        rms = np.sqrt(np.mean(err**2, axis=0)) if np.any(window) else np.full(3, np.nan)
        err_max = np.max(np.abs(err[:, others])) if np.any(window) else math.nan
        top = up & (load >= _STIFFNESS_FRACTION * p.load_n)
        stiffness = math.nan
        if np.count_nonzero(top) >= 3 and np.ptp(x[top]) > 1e-6:
            stiffness = float(np.polyfit(x[top], load[top], 1)[0])  # N/mm
        residual = float(mean(x, w.t_ramp_end - 0.1, w.t_ramp_end)[0])
        entries.append(
            {
                "flexion_deg": float(w.flexion_deg),
                "axis": p.axis,
                "load_n": float(mean(target, *t_hold)[0]),
                "load_measured_n": float(mean(load, *t_hold)[0]),
                "translation_mm": float(mean(x, *t_hold)[0]),
                "limited": limited,
                "constraint_force_rms_n": float(np.max(rms[others])),
                "constraint_force_rms_by_axis_n": {labels[i]: float(rms[i]) for i in others},
                "constraint_force_max_n": float(err_max),
                "load_error_rms_n": float(rms[axis.index]),
                "stiffness_at_load_n_per_mm": stiffness,
                "flexion_measured_deg": float(np.degrees(mean(angle, *t_hold)[0])),
                "neutral_position_mm": [
                    float(v) for v in -1e3 * mean(translation, w.t_ramp_start - 0.1, w.t_ramp_start)
                ],
                "ligament_tension_at_load_n": {
                    name: float(v)
                    for name, v in zip(
                        LIGAMENT_NAMES, mean(tensions, *t_hold, times=lig_t), strict=True
                    )
                },
                "residual_translation_mm": residual,
                "curve": {"load_n": levels, "translation_mm": curve_x},
                "complete": bool(sim_time_s >= w.t_ramp_end - 1e-9),
            }
        )
    return entries


def run_laxity(
    scenario: Scenario,
    protocol: LaxityProtocol,
    *,
    meshcat: Meshcat | None = None,
    record=None,
    progress: bool = False,
) -> tuple[dict, dict[str, np.ndarray], LaxityDiagram]:
    """Builds and simulates one protocol; returns (metrics, log, diagram handles).

    ``scenario.duration_s`` (if > 0) cuts the run short; entries whose unloading did not
    finish say ``complete: false``. Never raises for a fault inside the run: ``status``
    says how it ended.
    """
    ld = build_laxity_diagram(scenario, protocol, meshcat)
    kd = ld.knee
    duration = scenario.duration_s or kd.task.duration_s
    outcome = runner.simulate(
        kd.diagram,
        kd.diagram.CreateDefaultContext(),
        duration,
        seed=scenario.seed,
        progress=progress,
        meshcat=meshcat,
        record=record,
        setup=lambda context: kd.station.set_initial_state(context, kd.q0),
        stop_check=lambda context: kd.monitor.run_finished(
            kd.monitor.GetMyContextFromRoot(context)
        ),
    )
    log = kd.logs.arrays(kd.diagram, outcome.context)
    entries = evaluate_laxity(ld, log, outcome.sim_time_s)
    metrics = {
        "laxity": entries,
        "axis": protocol.axis,
        "protocol": asdict(protocol),
        "sim_time_s": outcome.sim_time_s,
        "wall_time_s": outcome.wall_time_s,
        "status": outcome.status,
    }
    return metrics, log, ld


@dataclass(frozen=True)
class LaxityJob:
    """A picklable (scenario, protocol) pair, for running protocols in worker processes."""

    scenario: Scenario
    protocol: LaxityProtocol
    extra: dict = field(default_factory=dict)


def run_job(job: LaxityJob) -> tuple[dict, dict[str, np.ndarray]]:
    """Runs one job in this process (a worker's entry point); returns (metrics, log)."""
    metrics, log, _ = run_laxity(job.scenario, job.protocol)
    metrics.update(job.extra)
    return metrics, log
