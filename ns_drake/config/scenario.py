"""Typed scenarios: every number a user may change, as dataclasses loaded from YAML.

A scenario is a tree of dataclasses (``Scenario`` at the root). Named scenarios live in
``ns_drake/scenarios/default.yaml`` (YAML anchors share common parts); a user file given
with ``--scenario FILE.yaml`` is merged over the named one, then ``--set key=value``
overrides are applied in order. The merged data is checked against the schema (unknown
keys, types) and the ranges declared on each field before it is loaded with
``pydrake.common.yaml.yaml_load_typed``, so a bad value fails before anything is built,
with one line that names the dotted key and the allowed range.
"""

import copy
import dataclasses
import math
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pydrake.common.yaml import yaml_load_typed

DEFAULT_SCENARIOS = Path(__file__).parent / "scenarios" / "default.yaml"


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader with YAML 1.2 floats: ``1e7`` and ``2.5e5`` are numbers.

    PyYAML follows YAML 1.1, where a float needs a dot (``1.0e7``); Drake's own YAML
    reader and users expect 1.2, so the float pattern is replaced.
    """


_Loader.yaml_implicit_resolvers = {
    k: [(tag, rx) for tag, rx in v if tag != "tag:yaml.org,2002:float"]
    for k, v in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def _yaml_load(text: str) -> Any:
    return yaml.load(text, Loader=_Loader)  # noqa: S506 - a SafeLoader subclass.


class ScenarioError(ValueError):
    """A scenario value is missing, unknown, of the wrong type or out of range."""


def _num(default: float, lo: float, hi: float, *, lo_open: bool = False, doc: str = "") -> Any:
    """A float field with an allowed interval ([lo, hi], or (lo, hi] with lo_open)."""
    return field(default=default, metadata={"range": (lo, hi, lo_open), "doc": doc})


def _int(default: int, lo: int, hi: int, doc: str = "") -> Any:
    return field(default=default, metadata={"range": (lo, hi, False), "doc": doc})


def _choice(default: str, *choices: str, doc: str = "") -> Any:
    return field(default=default, metadata={"choices": choices, "doc": doc})


def _vec(default: list[float], length: int, lo: float, hi: float, doc: str = "") -> Any:
    return field(
        default_factory=lambda: list(default),
        metadata={"length": length, "range": (lo, hi, False), "doc": doc},
    )


@dataclass
class PlantConfig:
    """MultibodyPlant settings. SAP is the default: TAMSI ignores actuator PD gains."""

    time_step: float = _num(1e-3, 1e-5, 1e-2, doc="discrete plant step [s]")
    discrete_contact_approximation: str = _choice("sap", "sap", "lagged", "similar")
    contact_model: str = _choice(
        "hydroelastic_with_fallback", "hydroelastic_with_fallback", "hydroelastic", "point"
    )


@dataclass
class RobotConfig:
    """The RX90B and its joint servo (the plant's implicit actuator PD)."""

    initial_q_deg: list[float] = _vec([0.0, 30.0, 100.0, 0.0, 50.0, 0.0], 6, -360.0, 360.0)
    servo_bandwidth_hz: float = _num(20.0, 0.5, 500.0, doc="servo natural frequency [Hz]")
    servo_damping_ratio: float = _num(1.0, 0.05, 10.0)
    gravity_feedforward: bool = True


@dataclass
class SensorConfig:
    """The 6-axis F/T sensor between flange and tool."""

    rate_hz: float = _num(4000.0, 10.0, 100000.0, doc="sampling rate [Hz]")
    noise_std_n: float = _num(0.15, 0.0, 100.0, doc="white force noise per axis [N]")
    noise_std_nm: float = _num(0.005, 0.0, 10.0, doc="white torque noise per axis [Nm]")
    bias_n: list[float] = _vec([0.0, 0.0, 0.0], 3, -1000.0, 1000.0)
    bias_nm: list[float] = _vec([0.0, 0.0, 0.0], 3, -100.0, 100.0)
    filter_time_constant_s: float = _num(0.0, 0.0, 10.0, doc="sensor-side PT1, 0 = off")
    gravity_compensation: bool = True


@dataclass
class EnvironmentConfig:
    """What the robot touches. The controller knows none of these numbers."""

    kind: str = _choice("none", "none", "flat", "corner", "plateau", "knee")
    position_m: list[float] = _vec([0.55, 0.0, 0.10], 3, -2.0, 2.0, doc="model origin")
    contact_modulus_pa: float = _num(2.5e5, 1e3, 1e11, lo_open=True)
    surface_offset_m: float = _num(0.0, -0.05, 0.05, doc="surface shift along its normal")
    relaxation_time_s: float = _num(0.002, 0.0, 1.0)
    friction: float = _num(0.2, 0.0, 2.0)
    point_stiffness_n_m: float = _num(1.0e4, 1.0, 1e9, doc="tool stiffness, point contact")


@dataclass
class ControllerConfig:
    """Gains of the null-space controllers (paper defaults) and of the baselines."""

    kind: str = _choice(
        "null_space",
        "null_space",
        "raibert_craig",
        "fisher_mujtaba",
        "tactile_motion",
        "admittance",
    )
    priority: str = _choice("position", "position", "force")
    force_coupling: str = _choice("diagonal", "diagonal", "full", doc="eq. 22 per axis or solved")
    rate_hz: float = _num(4000.0, 50.0, 20000.0)
    c: float = _num(1.0e4, 1.0, 1e9, doc="PT2 stiffness [N/m] (eq. 19)")
    d: float = _num(1.2, 0.01, 100.0, doc="PT2 damping [-]")
    T: float = _num(0.16, 1e-3, 10.0, doc="PT2 time constant [s]")
    force_filter_s: float = _num(0.04, 0.0, 10.0, doc="PT1 force filter [s]")
    position_gain: float = _num(20.0, 0.0, 1000.0, doc="task-space P gain [1/s]")
    orientation_gain: float = _num(20.0, 0.0, 1000.0, doc="attitude P gain [1/s]")
    k_n_min: float = _num(1e-4, 0.0, 1.0, doc="guard on k_n [m^2/rad^2 scale]")
    integral_limit_ns: float = _num(200.0, 0.0, 1e6, doc="|integral of force error| [N s]")
    contact_threshold_n: float = _num(2.0, 0.0, 1000.0, doc="eq. 25 low-force threshold")
    approach_speed_m_s: float = _num(0.01, 0.0, 1.0, lo_open=True, doc="out-of-contact cap")
    null_space_filter_s: float = _num(0.0, 0.0, 10.0, doc="PT1 on force-driven qdot")
    joint_speed_fraction: float = _num(0.5, 0.0, 1.0, lo_open=True)


@dataclass
class TaskConfig:
    """The task trajectories (contact logo or knee flexion)."""

    speed_mm_s: float = _num(20.0, 0.1, 500.0, doc="logo path peak speed")
    pause_s: float = _num(0.5, 0.0, 60.0, doc="pause at each corner")
    lead_in_s: float = _num(2.0, 0.0, 60.0, doc="contact set-up before the path")
    force_min_n: float = _num(10.0, 0.0, 1000.0)
    force_max_n: float = _num(50.0, 0.0, 1000.0)
    approach_gap_m: float = _num(0.002, 0.0, 0.05, doc="start height above nominal")
    flexion_max_deg: float = _num(11.5, 0.0, 120.0)
    flexion_rate_deg_s: float = _num(2.75, 0.01, 90.0)


@dataclass
class SafetyConfig:
    """Limits that protect the specimen; a violation stops the run safely."""

    enabled: bool = True
    max_force_n: float = _num(100.0, 0.0, 5000.0, lo_open=True, doc="|f| limit [N]")
    max_force_axis_n: float = _num(100.0, 0.0, 5000.0, lo_open=True, doc="per axis [N]")
    max_torque_nm: float = _num(20.0, 0.0, 1000.0, lo_open=True, doc="|tau| limit [Nm]")
    joint_margin_deg: float = _num(1.0, 0.0, 30.0, doc="stop this close to a joint limit")
    max_joint_speed_fraction: float = _num(0.9, 0.0, 1.0, lo_open=True)
    workspace_radius_m: float = _num(0.35, 0.0, 3.0, lo_open=True, doc="TCP from K origin")
    contact_loss_s: float = _num(0.5, 0.0, 60.0, doc="0 = no contact supervision")
    contact_threshold_n: float = _num(2.0, 0.0, 1000.0, doc="in contact above this [N]")
    stuck_samples: int = _int(200, 2, 1_000_000, doc="identical readings = dropout")
    rate_hz: float = _num(1000.0, 10.0, 20000.0, doc="monitor sampling rate")
    stop_ramp_s: float = _num(0.05, 1e-3, 5.0, doc="velocity ramp to zero on stop")


@dataclass
class FaultWindow:
    """A time window in which a fault is active; ``start_s < 0`` disables it."""

    start_s: float = _num(-1.0, -1.0, 36000.0)
    duration_s: float = _num(0.0, 0.0, 36000.0)


@dataclass
class FaultsConfig:
    """Faults injected into a run (tests, robustness studies)."""

    sensor_nan: FaultWindow = field(default_factory=FaultWindow)
    sensor_dropout: FaultWindow = field(default_factory=FaultWindow)
    surface_drop: FaultWindow = field(default_factory=FaultWindow)
    surface_drop_depth_m: float = _num(0.0, 0.0, 0.1, doc="how far the surface falls")
    soft_patch_x_m: float = _num(1.0, -1.0, 1.0, doc="flat surface: soft beyond this x")
    soft_patch_stiffness_n_m: float = _num(100.0, 1.0, 1e9, doc="point stiffness there")


@dataclass
class LigamentConfig:
    """One tension-only Blankevoort ligament (rope) between femur and tibia."""

    enabled: bool = True
    stiffness_n: float = _num(5000.0, 0.0, 1e6, doc="k per unit strain [N]")
    reference_strain: float = _num(0.02, -0.5, 0.5, doc="strain in the reference pose")
    damping_ns: float = _num(3.0, 0.0, 1e4, doc="damping per unit strain rate [N s]")
    femur_insertion_m: list[float] = _vec([0.0, 0.0, 0.0], 3, -0.5, 0.5)
    tibia_insertion_m: list[float] = _vec([0.0, 0.0, 0.0], 3, -0.5, 0.5)


@dataclass
class LigamentsConfig:
    acl: LigamentConfig = field(default_factory=LigamentConfig)
    pcl: LigamentConfig = field(default_factory=LigamentConfig)
    mcl: LigamentConfig = field(default_factory=LigamentConfig)
    lcl: LigamentConfig = field(default_factory=LigamentConfig)


@dataclass
class Scenario:
    """Root of a scenario; ``duration_s = 0`` means the task's own length."""

    name: str = "unnamed"
    seed: int = _int(0, 0, 2**31 - 1)
    duration_s: float = _num(0.0, 0.0, 36000.0)
    plant: PlantConfig = field(default_factory=PlantConfig)
    robot: RobotConfig = field(default_factory=RobotConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    environment: EnvironmentConfig = field(default_factory=EnvironmentConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    task: TaskConfig = field(default_factory=TaskConfig)
    safety: SafetyConfig = field(default_factory=SafetyConfig)
    ligaments: LigamentsConfig = field(default_factory=LigamentsConfig)
    faults: FaultsConfig = field(default_factory=FaultsConfig)


# ---------------------------------------------------------------------------------------
# Checking raw data against the schema, before yaml_load_typed sees it.


def _describe(meta: dict[str, Any]) -> str:
    if "choices" in meta:
        return "one of " + ", ".join(meta["choices"])
    lo, hi, lo_open = meta["range"]
    return f"a number in {'(' if lo_open else '['}{lo:g}, {hi:g}]"


def _check_number(key: str, value: Any, meta: dict[str, Any], integer: bool) -> None:
    if isinstance(value, bool) or not isinstance(value, int | float):
        kind = "an integer" if integer else "a number"
        raise ScenarioError(f"{key}: expected {kind}, got {value!r}")
    if integer and not isinstance(value, int):
        raise ScenarioError(f"{key}: expected an integer, got {value!r}")
    if not math.isfinite(value):
        raise ScenarioError(f"{key}: {value!r} is not finite; allowed {_describe(meta)}")
    if "range" in meta:
        lo, hi, lo_open = meta["range"]
        if value > hi or value < lo or (lo_open and value == lo):
            raise ScenarioError(f"{key}: {value!r} is out of range; allowed {_describe(meta)}")


def _check(data: Any, cls: type, prefix: str) -> None:
    if not isinstance(data, dict):
        raise ScenarioError(f"{prefix or 'scenario'}: expected a mapping, got {data!r}")
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if key not in fields:
            raise ScenarioError(f"{dotted}: unknown key; allowed keys: {', '.join(fields)}")
        tp, meta = hints[key], dict(fields[key].metadata)
        if dataclasses.is_dataclass(tp):
            _check(value, tp, dotted + ".")
        elif tp is bool:
            if not isinstance(value, bool):
                raise ScenarioError(f"{dotted}: expected true or false, got {value!r}")
        elif tp is str:
            if not isinstance(value, str):
                raise ScenarioError(f"{dotted}: expected a string, got {value!r}")
            if "choices" in meta and value not in meta["choices"]:
                raise ScenarioError(f"{dotted}: {value!r} is not {_describe(meta)}")
        elif tp in (float, int):
            _check_number(dotted, value, meta, integer=tp is int)
        elif typing.get_origin(tp) is list:
            if not isinstance(value, list) or len(value) != meta.get("length", len(value)):
                n = meta.get("length")
                raise ScenarioError(f"{dotted}: expected a list of {n} numbers, got {value!r}")
            for i, v in enumerate(value):
                _check_number(f"{dotted}[{i}]", v, meta, integer=False)
        else:  # pragma: no cover - a schema field of a type this checker does not know.
            raise TypeError(f"unsupported schema type {tp} for {dotted}")


def _cross_check(s: Scenario) -> None:
    """Constraints between fields that single ranges cannot express."""
    if s.task.force_min_n > s.task.force_max_n:
        raise ScenarioError(
            f"task.force_min_n: {s.task.force_min_n:g} exceeds task.force_max_n "
            f"({s.task.force_max_n:g}); allowed a number in [0, task.force_max_n]"
        )


# ---------------------------------------------------------------------------------------
# Loading.


def _read_yaml(path: Path) -> Any:
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise ScenarioError(f"scenario file {path}: cannot be read ({e.strerror})") from None
    try:
        return _yaml_load(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise ScenarioError(f"scenario file {path}: malformed YAML{where}") from None


def _merge(base: dict[str, Any], extra: dict[str, Any]) -> dict[str, Any]:
    out = copy.deepcopy(base)
    for k, v in extra.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def _apply_override(data: dict[str, Any], assignment: str) -> None:
    key, sep, text = assignment.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(f"--set {assignment!r}: expected key=value with a dotted key")
    try:
        value = _yaml_load(text) if text.strip() else ""
    except yaml.YAMLError:
        raise ScenarioError(f"{key}: value {text!r} is not valid YAML") from None
    parts = key.split(".")
    node: Any = data
    cls: Any = Scenario
    for i, part in enumerate(parts):
        names = {f.name for f in dataclasses.fields(cls)}
        if part not in names:
            where = ".".join(parts[: i + 1])
            raise ScenarioError(f"{where}: unknown key; allowed keys: {', '.join(sorted(names))}")
        hint = typing.get_type_hints(cls)[part]
        if i == len(parts) - 1:
            node[part] = value
        else:
            if not dataclasses.is_dataclass(hint):
                raise ScenarioError(f"{'.'.join(parts[: i + 1])}: is not a group of keys")
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ScenarioError(f"{'.'.join(parts[: i + 1])}: expected a mapping")
            cls = hint


def scenario_names(path: Path = DEFAULT_SCENARIOS) -> list[str]:
    """Names of the scenarios defined in a named-scenario file."""
    data = _read_yaml(path)
    return [k for k in data if not k.startswith(".")]


def load_scenario(
    name: str,
    *,
    scenario_file: str | Path | None = None,
    overrides: typing.Sequence[str] = (),
    named_file: Path = DEFAULT_SCENARIOS,
) -> Scenario:
    """Loads the named scenario, merges ``scenario_file`` over it, applies ``overrides``.

    Raises:
        ScenarioError: with a one-line message naming the key and the allowed range.
    """
    named = _read_yaml(named_file)
    if name not in named:
        raise ScenarioError(f"scenario {name!r}: unknown; known: {', '.join(scenario_names())}")
    data = copy.deepcopy(named[name]) or {}
    if scenario_file is not None:
        extra = _read_yaml(Path(scenario_file))
        if extra is None:
            extra = {}
        if not isinstance(extra, dict):
            raise ScenarioError(f"scenario file {scenario_file}: expected a mapping at the top")
        data = _merge(data, extra)
    for assignment in overrides:
        _apply_override(data, assignment)
    data.setdefault("name", name)
    return scenario_from_data(data)


def scenario_from_data(data: dict[str, Any]) -> Scenario:
    """Checks raw data against the schema and ranges, then loads it typed."""
    _check(data, Scenario, "")
    scenario = yaml_load_typed(schema=Scenario, data=yaml.safe_dump(data), defaults=Scenario())
    validate(scenario)
    return scenario


def validate(scenario: Scenario) -> None:
    """Checks every field of an already-built scenario (e.g. made in Python)."""
    _check(dataclasses.asdict(scenario), Scenario, "")
    _cross_check(scenario)


def scenario_to_yaml(scenario: Scenario) -> str:
    """The complete scenario as YAML (written beside results for reproducibility)."""
    return yaml.safe_dump(dataclasses.asdict(scenario), sort_keys=False)
