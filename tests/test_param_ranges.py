"""Every parameter of the compressor, pump, belt/engine, runtime, bus and mapping sections has a physical range.

The range is written in the parameter's comment in ``config/default.yaml``
(``[low, high]``, ``(`` / ``)`` for an open end, a bound may name a sibling
key; a table's rows, e.g. ``mapping.inputs``, are ranged once in the table's comment, by field name) and
checked by the section's dataclass.  Walking the dataclasses, for
every number (and every number of a list) this test reads the documented
range, asserts the shipped default lies inside it, and asserts that a value
just beyond each end is refused by ``__post_init__`` naming the field: the
documentation and the check cannot drift apart, and no number is unbounded.
(The alternator's and battery's sections are ranged by their own package.)
"""

from __future__ import annotations

import dataclasses
import re
import subprocess
import sys
import types
import typing
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, Union, get_args, get_origin, get_type_hints

import pytest

from auxhil.config import DEFAULT_CONFIG, load_config
from auxhil.errors import ConfigError
from auxhil.params import ParameterError

#: the sections whose every number is ranged here
SECTIONS = ("runtime", "belt", "bus", "pump", "compressor", "mapping")

_NUMBER = r"[-+]?[0-9.]+(?:e[-+]?[0-9]+)?|[a-z_]+"
_RANGE = re.compile(rf"(?:\b(?P<name>\w+) )?(?P<lb>[\[(])(?P<lo>{_NUMBER}), (?P<hi>{_NUMBER})(?P<hb>[\])])")


def _comments() -> dict[str, str]:
    """Dotted key path -> the comment of its line in the shipped parameter file."""
    out: dict[str, str] = {}
    stack: list[tuple[int, str]] = []
    for line in DEFAULT_CONFIG.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^(\s*)([A-Za-z0-9_]+):(.*)$", line)
        if not m or line.lstrip().startswith("#"):
            continue
        indent = len(m.group(1))
        while stack and stack[-1][0] >= indent:
            stack.pop()
        stack.append((indent, m.group(2)))
        _, _, comment = m.group(3).partition("# ")
        out[".".join(k for _, k in stack)] = comment
    return out


def _numeric(tp: Any) -> tuple[type, bool] | None:
    """(int or float, is a list) for a numeric field type (optional or a tuple of numbers), else None."""
    if get_origin(tp) in (Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        return _numeric(args[0]) if len(args) == 1 else None
    if tp in (int, float):
        return tp, False
    if get_origin(tp) is tuple and len(get_args(tp)) == 2 and get_args(tp)[1] is Ellipsis:
        inner = get_args(tp)[0]
        return (inner, True) if inner in (int, float) else None
    return None


@dataclasses.dataclass(frozen=True)
class _Field:
    path: str
    owner: Any
    name: str
    kind: type
    is_list: bool


def _walk(obj: Any, path: str) -> Iterator[_Field]:
    hints = get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        tp = hints[f.name]
        num = _numeric(tp)
        if num is not None:
            yield _Field(f"{path}.{f.name}", obj, f.name, *num)
        elif dataclasses.is_dataclass(value):
            yield from _walk(value, f"{path}.{f.name}")
        elif get_origin(tp) in (Mapping, typing.Mapping, dict) and all(map(dataclasses.is_dataclass, value.values())):
            for key, item in value.items():
                yield from _walk(item, f"{path}.{f.name}.{key}")


def _fields() -> list[_Field]:
    config = load_config()
    return [fld for name in SECTIONS for fld in _walk(config.sections[name], name)]


def _bound(token: str, owner: Any) -> float:
    """A documented bound: a number, or the value of a sibling key."""
    try:
        return float(token)
    except ValueError:
        return float(getattr(owner, token))


def _documented(fld: _Field, comments: dict[str, str]) -> re.Match[str] | None:
    path = fld.path
    comment = comments.get(path)
    if comment is None:  # a key of a flow mapping ({gamma: ..., C: ...}): its line's comment, or its table's, by name
        parts = path.split(".")[:-1]
        while parts:
            comment = comments.get(".".join(parts), "")
            found = next((m for m in _RANGE.finditer(comment) if m.group("name") == fld.name), None)
            if found is not None:
                return found
            parts.pop()
        return None
    return next(_RANGE.finditer(comment), None)


def _beyond(fld: _Field, value: float, up: bool, open_end: bool) -> Any:
    """A value just beyond the end ``value`` of the range (the end itself when the range is open there)."""
    if fld.kind is int:
        v: float = int(value) + (0 if open_end else (1 if up else -1))
    else:
        step = max(abs(value), 1e-12) * 1e-6
        v = value if open_end else value + (step if up else -step)
    if not fld.is_list:
        return v
    current = tuple(getattr(fld.owner, fld.name)) or (v,)
    # the largest element raised, or the smallest lowered: an ordered list stays ordered
    return (*current[:-1], v) if up else (v, *current[1:])


def _refused(fld: _Field, value: Any) -> bool:
    try:
        dataclasses.replace(fld.owner, **{fld.name: value})
    except ParameterError as err:
        return fld.name in [name for name, _ in err.pairs]
    return False


def test_every_number_has_a_documented_range_that_holds_its_default_and_is_enforced() -> None:
    comments = _comments()
    fields = _fields()
    assert len(fields) > 80  # the walk reaches every section's numbers, nested ones included
    undocumented, outside, unchecked = [], [], []
    for fld in fields:
        m = _documented(fld, comments)
        if m is None:
            undocumented.append(fld.path)
            continue
        lo, hi = _bound(m.group("lo"), fld.owner), _bound(m.group("hi"), fld.owner)
        low_open, high_open = m.group("lb") == "(", m.group("hb") == ")"
        default = getattr(fld.owner, fld.name)
        values = [] if default is None else list(default) if fld.is_list else [default]
        for v in values:
            if not ((v > lo if low_open else v >= lo) and (v < hi if high_open else v <= hi)):
                outside.append(f"{fld.path} = {v} not in {m.group(0)}")
        for up, end, open_end in ((True, hi, high_open), (False, lo, low_open)):
            if not _refused(fld, _beyond(fld, end, up, open_end)):
                unchecked.append(f"{fld.path}: {'above' if up else 'below'} {m.group(0)} accepted")
        absurd = 10**12 if fld.kind is int else 1e308
        if not _refused(fld, _beyond(fld, absurd, True, True)):
            unchecked.append(f"{fld.path}: {absurd:g} accepted")
    assert undocumented == [], "no [low, high] in the comment of these keys in config/default.yaml"
    assert outside == []
    assert unchecked == []


def test_the_ranges_are_written_once_per_key() -> None:
    # the test above reads the first range of a comment: a second one would be ignored, so there is none
    comments = _comments()
    doubles = [p for p, c in comments.items() if p.split(".")[0] in SECTIONS and len(_RANGE.findall(c)) > 1
               and not p.startswith(("compressor.refrigerants.", "mapping."))]  # tables: ranges by field name
    assert doubles == []


def test_a_pump_inertia_of_1e308_is_refused_by_check_in_one_line(tmp_path: Path) -> None:
    path = tmp_path / "absurd.yaml"
    text = DEFAULT_CONFIG.read_text(encoding="utf-8").replace("inertia_kg_m2: 1.2e-3 ", "inertia_kg_m2: 1.0e+308", 1)
    path.write_text(text.replace("../dbc/", f"{DEFAULT_CONFIG.parent.parent / 'dbc'}/"), encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert list(info.value.problems) == ["pump.inertia_kg_m2: expected a number in [0.0, 0.1], but got 1e+308"]
    proc = subprocess.run([sys.executable, "-m", "auxhil", "check", str(path)], capture_output=True, text=True,
                          check=False)
    assert proc.returncode == 1
    lines = [line for line in proc.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "pump.inertia_kg_m2: expected a number in [0.0, 0.1], but got 1e+308" in lines[0]
    assert "inertia_kg_m2: 1.2e-3          # kg m2 rotor + vanes + pulley; [0, 0.1]" in DEFAULT_CONFIG.read_text()


@pytest.mark.parametrize(
    ("key", "value", "line"),
    [
        ("mapping.timeout_cycles", 101.0, "mapping.timeout_cycles: expected a number in [1, 100], but got 101.0"),
        ("mapping.cycle_s", {"SIM_Pump": 61.0},
         "mapping.cycle_s.SIM_Pump: expected a period in [0.0001, 60] s, but got 61.0"),
        ("mapping.cycle_s", {"SIM_Pump": 1e-5},
         "mapping.cycle_s.SIM_Pump: expected a period in [0.0001, 60] s, but got 1e-05"),
        ("mapping.inputs.engine_speed_rpm.factor", 1e308,
         "mapping.inputs.engine_speed_rpm.factor: expected a number in [-1e+06, 1e+06] other than 0, but got 1e+308"),
        ("mapping.inputs.engine_speed_rpm.timeout_s", 3601.0,
         "mapping.inputs.engine_speed_rpm.timeout_s: expected a number in (0, 3600] s or null, but got 3601.0"),
        ("mapping.inputs.engine_speed_rpm.fallback", 9000.0,
         "mapping.inputs.engine_speed_rpm.fallback: expected a number in [0, 8000] rpm (the input's physical range), "
         "'hold' or null, but got 9000.0"),
        ("mapping.inputs.steering_torque_nm.fallback", -21.0,
         "mapping.inputs.steering_torque_nm.fallback: expected a number in [-20, 20] Nm (the input's physical range), "
         "'hold' or null, but got -21.0"),
        ("mapping.outputs.SIM_Pump.factors", {"PumpPressure": -2e6},
         "mapping.outputs.SIM_Pump.factors.PumpPressure: expected a number in [-1e+06, 1e+06] other than 0, but got "
         "-2000000.0"),
        ("mapping.measured.alt_current_a.factor", 0.0,
         "mapping.measured.alt_current_a.factor: expected a number in [-1e+06, 1e+06] other than 0, but got 0.0"),
    ],
)
def test_a_mapping_number_out_of_its_range_is_one_line_naming_its_key(key: str, value: Any, line: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_config(None, {key: value})
    assert list(info.value.problems) == [line]


def test_the_mapping_ranges_hold_the_shipped_values_and_their_ends() -> None:
    base = load_config()
    for key, value in (("mapping.timeout_cycles", 1.0), ("mapping.timeout_cycles", 100.0),
                       ("mapping.cycle_s", {"SIM_Pump": 1e-4}), ("mapping.cycle_s", {"SIM_Pump": 60.0}),
                       ("mapping.inputs.engine_speed_rpm.factor", -1e6),
                       ("mapping.inputs.engine_speed_rpm.timeout_s", 3600.0),
                       ("mapping.inputs.engine_speed_rpm.fallback", 8000.0),
                       ("mapping.inputs.engine_speed_rpm.fallback", "hold")):
        assert load_config(None, {key: value}).raw != base.raw


def test_an_e2e_timeout_beyond_an_hour_is_refused_at_resolve_naming_its_key() -> None:
    from auxhil.bus.codec import Codec  # noqa: PLC0415 - only this test needs the databases

    config = load_config(None, {"mapping.e2e.ECU_AcCommand.timeout_s": 3601.0})
    with pytest.raises(ConfigError) as info:
        Codec.from_config(config, ("ac_torque_nm",))
    assert "mapping.e2e.ECU_AcCommand.timeout_s: expected a time in (0, 3600] s or null, but got 3601.0" in str(
        info.value)


@pytest.mark.parametrize(
    ("key", "value", "line"),
    [
        ("inputs.engine_speed_rpm", 1e9,
         "inputs.engine_speed_rpm: expected a number in [0.0, 8000.0], but got 1000000000.0"),
        ("inputs.ac_duty", 1.5, "inputs.ac_duty: expected a number in [0.0, 1.0], but got 1.5"),
    ],
)
def test_an_input_default_beyond_the_inputs_physical_range_is_one_line_naming_its_key(
        key: str, value: float, line: str) -> None:
    with pytest.raises(ConfigError) as info:
        load_config(None, {key: value})
    assert list(info.value.problems) == [line]
