"""Scenario loading, overrides and validation: bad input fails early, naming the key."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from ns_drake.config.scenario import (
    Scenario,
    ScenarioError,
    load_scenario,
    scenario_names,
    scenario_to_yaml,
    validate,
)

ROOT = Path(__file__).resolve().parent.parent


def test_every_named_scenario_loads_and_validates():
    names = scenario_names()
    assert {"station_demo", "flat_contact"} <= set(names)
    for name in names:
        s = load_scenario(name)
        assert isinstance(s, Scenario) and s.name == name
        validate(s)


def test_overrides_apply_in_order_with_types():
    s = load_scenario(
        "station_demo",
        overrides=[
            "controller.T=0.2",
            "controller.T=0.25",
            "seed=7",
            "controller.priority=force",
            "ligaments.acl.enabled=false",
            "sensor.bias_n=[1, 2, 3]",
        ],
    )
    assert s.controller.T == 0.25 and s.seed == 7 and s.controller.priority == "force"
    assert s.ligaments.acl.enabled is False and s.sensor.bias_n == [1.0, 2.0, 3.0]


def test_scenario_file_merges_over_the_named_one(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text("controller:\n  d: 2.0\nsensor:\n  noise_std_n: 0.0\n")
    s = load_scenario("station_demo", scenario_file=f)
    assert s.controller.d == 2.0 and s.sensor.noise_std_n == 0.0
    assert s.sensor.rate_hz == 4000.0  # Untouched keys keep the named scenario's value.


def test_round_trip_through_yaml(tmp_path):
    s = load_scenario("flat_contact", overrides=["controller.c=12345.0"])
    f = tmp_path / "s.yaml"
    f.write_text(scenario_to_yaml(s))
    again = load_scenario("flat_contact", scenario_file=f)
    assert again == s


BAD_OVERRIDES = [
    ("controller.T=-1", "controller.T", "[0.001, 10]"),
    ("controller.T=0", "controller.T", "[0.001, 10]"),
    ("controller.T=abc", "controller.T", "expected a number"),
    ("controller.T=.nan", "controller.T", "not finite"),
    ("controller.c=0.5", "controller.c", "[1, 1e+09]"),
    ("controller.d=true", "controller.d", "expected a number"),
    ("controller.rate_hz=1e7", "controller.rate_hz", "[50, 20000]"),
    ("controller.kind=pid", "controller.kind", "one of null_space"),
    ("controller.priority=both", "controller.priority", "one of position, force"),
    ("controller.gain=3", "controller.gain", "unknown key"),
    ("contrller.T=0.2", "contrller", "unknown key"),
    ("seed=-1", "seed", "[0, 2.14748e+09]"),
    ("seed=1.5", "seed", "expected an integer"),
    ("duration_s=-2", "duration_s", "[0, 36000]"),
    ("plant.time_step=0", "plant.time_step", "[1e-05, 0.01]"),
    ("plant.time_step=0.1", "plant.time_step", "[1e-05, 0.01]"),
    (
        "plant.discrete_contact_approximation=tamsi",
        "plant.discrete_contact_approximation",
        "one of sap",
    ),
    ("sensor.noise_std_n=-0.1", "sensor.noise_std_n", "[0, 100]"),
    ("sensor.filter_time_constant_s=20", "sensor.filter_time_constant_s", "[0, 10]"),
    ("sensor.bias_n=[1, 2]", "sensor.bias_n", "list of 3 numbers"),
    ("sensor.bias_n=[1, 2, x]", "sensor.bias_n[2]", "expected a number"),
    ("environment.contact_modulus_pa=0", "environment.contact_modulus_pa", "(1000, 1e+11]"),
    ("environment.surface_offset_m=0.5", "environment.surface_offset_m", "[-0.05, 0.05]"),
    ("environment.kind=moon", "environment.kind", "one of none"),
    ("safety.max_force_n=0", "safety.max_force_n", "(0, 5000]"),
    ("ligaments.acl.stiffness_n=-5", "ligaments.acl.stiffness_n", "[0, 1e+06]"),
    ("ligaments.acl.enabled=maybe", "ligaments.acl.enabled", "true or false"),
    ("ligaments.xcl.enabled=false", "ligaments.xcl", "unknown key"),
    ("robot.initial_q_deg=[0, 0, 0]", "robot.initial_q_deg", "list of 6 numbers"),
    ("robot.servo_bandwidth_hz=0", "robot.servo_bandwidth_hz", "[0.5, 500]"),
    ("controller=3", "controller", "expected a mapping"),
    ("controller.T.x=3", "controller.T", "not a group of keys"),
    ("task.force_min_n=80", "task.force_min_n", "exceeds task.force_max_n"),
    ("noequals", "noequals", "expected key=value"),
]


@pytest.mark.parametrize("override,key,allowed", BAD_OVERRIDES)
def test_bad_override_names_key_and_allowed_range(override, key, allowed):
    with pytest.raises(ScenarioError) as info:
        load_scenario("station_demo", overrides=[override])
    message = str(info.value)
    assert "\n" not in message
    assert key in message and allowed in message, message


def test_malformed_yaml_and_unreadable_files(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("controller: {T: [1, 2\n")
    with pytest.raises(ScenarioError, match="malformed YAML"):
        load_scenario("station_demo", scenario_file=bad)
    with pytest.raises(ScenarioError, match="cannot be read"):
        load_scenario("station_demo", scenario_file=tmp_path / "missing.yaml")
    top = tmp_path / "list.yaml"
    top.write_text("- 1\n- 2\n")
    with pytest.raises(ScenarioError, match="expected a mapping at the top"):
        load_scenario("station_demo", scenario_file=top)
    unknown = tmp_path / "unknown.yaml"
    unknown.write_text("controller:\n  Tee: 0.1\n")
    with pytest.raises(ScenarioError, match="controller.Tee: unknown key"):
        load_scenario("station_demo", scenario_file=unknown)
    with pytest.raises(ScenarioError, match="scenario 'nope': unknown"):
        load_scenario("nope")


def test_a_script_exits_nonzero_with_one_line_before_simulating(tmp_path):
    proc = subprocess.run(
        [
            sys.executable,
            str(ROOT / "diagrams" / "station_demo.py"),
            "--out",
            str(tmp_path),
            "--set",
            "controller.T=-1",
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert lines == ["error: controller.T: -1 is out of range; allowed a number in [0.001, 10]"], (
        proc.stderr
    )
    assert not (tmp_path / "metrics.json").exists()


# Property-based: any value for any numeric key either loads (and is then in range) or
# fails with a one-line ScenarioError that names the key.
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

NUMERIC_KEYS = [
    "controller.T",
    "controller.c",
    "controller.d",
    "controller.rate_hz",
    "sensor.noise_std_n",
    "environment.contact_modulus_pa",
    "environment.surface_offset_m",
    "safety.max_force_n",
    "plant.time_step",
    "ligaments.acl.stiffness_n",
    "seed",
    "duration_s",
]
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**12), 10**12),
    st.booleans(),
    st.text(max_size=8),
    st.lists(st.floats(-1, 1), max_size=3),
    st.none(),
)


@settings(max_examples=300, deadline=None)
@given(key=st.sampled_from(NUMERIC_KEYS), value=VALUES)
def test_any_value_loads_in_range_or_fails_naming_the_key(key, value):
    import yaml as _yaml

    text = _yaml.safe_dump(value, default_flow_style=True).strip()
    if text.endswith("..."):
        text = text[:-3].strip()
    try:
        s = load_scenario("station_demo", overrides=[f"{key}={text}"])
    except ScenarioError as e:
        message = str(e)
        assert "\n" not in message and key.split(".")[0] in message, message
        return
    got = s
    for part in key.split("."):
        got = getattr(got, part)
    assert isinstance(got, int | float) and not isinstance(got, bool)
    assert got == got  # not NaN
