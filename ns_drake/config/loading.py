"""Loading a scenario in layers with Drake's YAML loader, and its errors in one line.

``load_scenario`` reads three layers, each loaded by ``yaml_load_typed(...,
defaults=<the result so far>)``: the named scenario (``child_name=`` of the named file,
whose YAML anchors and ``<<:`` merge keys the loader resolves), then ``--scenario
FILE.yaml``, then every ``--set key=value`` as the snippet ``{key: {sub: value}}``, in
order. Drake decides what loads (types, unknown keys: ``allow_yaml_with_no_schema`` is
off; numbers written ``1e7`` are read as floats); ``validation.validate`` then checks
ranges, choices and cross-field rules on the typed result.

Drake's messages name only the innermost field (``'T'``), so a refused layer is loaded
again leaf by leaf to find the dotted key, and the message is reworded to one line that
names it and what it may be, e.g. ``contrller: unknown key; allowed keys: ...``.
"""

import typing
from pathlib import Path
from typing import Any

from pydrake.common.yaml import yaml_dump, yaml_dump_typed, yaml_load, yaml_load_typed

from ns_drake.config.schema import Scenario
from ns_drake.config.validation import (
    KINDS,
    ScenarioError,
    is_struct,
    show,
    struct_fields,
    unwrap_optional,
    validate,
    wrong_type,
)

DEFAULT_SCENARIOS = Path(__file__).parent / "scenarios" / "default.yaml"

# What Drake's loader raises for data that does not fit the schema (it asserts a mapping
# where a group of keys is due, and lets Python's float()/int() and iteration fail).
_DRAKE_ERRORS = (RuntimeError, ValueError, TypeError, AssertionError, AttributeError, KeyError)


# ---------------------------------------------------------------------------------------
# Raw YAML (for names, top-level shape and locating errors; values are loaded by Drake).


def _read_text(path: Path) -> str:
    try:
        return Path(path).read_text()
    except OSError as e:
        raise ScenarioError(f"scenario file {path}: cannot be read ({e.strerror})") from None


def _parse(text: str, path: Path) -> Any:
    """The untyped YAML document (None if empty), or a one-line error with its line."""
    if not text.strip():
        return None
    try:
        return yaml_load(data=text)
    except Exception as e:  # PyYAML's YAMLError, raised inside Drake's reader.
        mark = getattr(e, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise ScenarioError(f"scenario file {path}: malformed YAML{where}") from None


def _leaves(raw: Any, parts: tuple = ()) -> list[tuple[tuple, Any]]:
    """``(key path, value)`` of every leaf of a raw mapping (lists are leaves)."""
    if isinstance(raw, dict) and (raw or not parts):
        return [leaf for k, v in raw.items() for leaf in _leaves(v, (*parts, k))]
    return [(parts, raw)]


def _snippet(parts: tuple, value: Any) -> str:
    """``{a: {b: value}}`` for the path (a, b), as YAML text."""
    for part in reversed(parts):
        value = {part: value}
    return yaml_dump(value)


# ---------------------------------------------------------------------------------------
# One layer, and Drake's errors reworded.


def _drake_load(base: Scenario, text: str, child_name: str | None = None) -> Scenario:
    return yaml_load_typed(schema=Scenario, data=text, child_name=child_name, defaults=base)


def _load_layer(
    base: Scenario, text: str, raw: dict, origin: str, child_name: str | None = None
) -> Scenario:
    """``text`` loaded over ``base``; ``raw`` is its parsed mapping, to locate an error."""
    try:
        return _drake_load(base, text, child_name)
    except _DRAKE_ERRORS as error:
        for parts, value in _leaves(raw):
            try:
                _drake_load(base, _snippet(parts, value))
            except _DRAKE_ERRORS as leaf_error:
                raise ScenarioError(_reword(base, parts, value, leaf_error)) from None
        first = (str(error).splitlines() or [type(error).__name__])[0]
        raise ScenarioError(f"{origin}: {first}") from None


def _reword(base: Scenario, parts: tuple, value: Any, error: Exception) -> str:
    """Drake refused ``{parts: value}`` alone: say which key and what it may be."""
    tp, meta = Scenario, {}
    for i, part in enumerate(parts):
        key = ".".join(map(str, parts[: i + 1]))
        fields = struct_fields(tp)
        if part not in fields:
            return f"{key}: unknown key; allowed keys: {', '.join(sorted(fields))}"
        tp, meta = unwrap_optional(fields[part][0]), fields[part][1]
        if i < len(parts) - 1 and not is_struct(tp):
            return f"{key}: is not a group of keys"
    key = ".".join(map(str, parts))
    if is_struct(tp):
        return f"{key}: expected a mapping, got {show(value)}"
    if typing.get_origin(tp) is list:
        for i, item in enumerate(value if isinstance(value, list) else []):
            try:
                _drake_load(base, _snippet(parts, [item]))
            except _DRAKE_ERRORS:
                return f"{key}[{i}]: expected a number, got {show(item)}"
        count = meta.get("length") or f"{meta.get('min_length', 0)} or more"
        return f"{key}: expected a list of {count} numbers, got {show(value)}"
    if tp in KINDS:
        return str(wrong_type(key, tp, value))
    return f"{key}: {str(error).splitlines()[0]}"  # pragma: no cover - no such field today


def apply_override(scenario: Scenario, assignment: str) -> Scenario:
    """``key=value`` (a dotted key, a YAML value) loaded over ``scenario``; not validated."""
    key, sep, text = assignment.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError(f"--set {assignment!r}: expected key=value with a dotted key")
    try:
        value = yaml_load(data=text) if text.strip() else ""
    except Exception:  # PyYAML's YAMLError, raised inside Drake's reader.
        raise ScenarioError(f"{key}: value {text!r} is not valid YAML") from None
    parts = tuple(key.split("."))
    if parts[0].startswith("_"):  # Drake's reader would drop it silently as private.
        raise ScenarioError(_reword(scenario, parts, value, KeyError(key)))
    raw = value
    for part in reversed(parts):
        raw = {part: raw}
    return _load_layer(scenario, yaml_dump(raw), raw, f"--set {key}")


# ---------------------------------------------------------------------------------------
# The public API.


def _named(path: Path) -> tuple[str, dict]:
    text = _read_text(path)
    raw = _parse(text, path)
    if not isinstance(raw, dict):
        raise ScenarioError(f"scenario file {path}: expected a mapping of named scenarios")
    return text, raw


def scenario_names(path: Path = DEFAULT_SCENARIOS) -> list[str]:
    """Names of the scenarios defined in a named-scenario file (``.name`` keys are shared
    blocks for YAML anchors, not scenarios)."""
    return [k for k in _named(path)[1] if not str(k).startswith(".")]


def load_scenario(
    name: str,
    *,
    scenario_file: str | Path | None = None,
    overrides: typing.Sequence[str] = (),
    named_file: Path = DEFAULT_SCENARIOS,
) -> Scenario:
    """The named scenario, then ``scenario_file`` over it, then each override in order.

    Raises:
        ScenarioError: with a one-line message naming the key and the allowed range.
    """
    text, raw = _named(named_file)
    names = [k for k in raw if not str(k).startswith(".")]
    if name not in names:
        raise ScenarioError(f"scenario {name!r}: unknown; known: {', '.join(names)}")
    scenario = Scenario(name=name)
    if raw[name] is not None:
        scenario = _load_layer(scenario, text, raw[name], f"scenario {name}", child_name=name)
    if scenario_file is not None:
        text = _read_text(Path(scenario_file))
        data = _parse(text, scenario_file)
        if data is not None and not isinstance(data, dict):
            raise ScenarioError(f"scenario file {scenario_file}: expected a mapping at the top")
        if data:
            scenario = _load_layer(scenario, text, data, f"scenario file {scenario_file}")
    for assignment in overrides:
        scenario = apply_override(scenario, assignment)
    validate(scenario)
    return scenario


def scenario_from_data(data: dict[str, Any]) -> Scenario:
    """A scenario from untyped data (as YAML would give it) over the defaults, validated."""
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario: expected a mapping, got {show(data)}")
    scenario = _load_layer(Scenario(), yaml_dump(data), data, "scenario")
    validate(scenario)
    return scenario


def scenario_to_yaml(scenario: Scenario) -> str:
    """The complete scenario as YAML (written beside results for reproducibility; loads
    back with ``--scenario``). Optional fields left unset (None) are omitted."""
    return yaml_dump_typed(scenario)
