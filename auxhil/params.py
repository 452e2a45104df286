"""Typed, frozen parameter objects built from plain YAML data.

Every parameter section is a frozen dataclass whose fields carry their unit
in the name (``inertia_kg_m2``) and a ``#:`` comment saying what they are.
Range checks live in ``__post_init__`` through :class:`Checks`, so a
dataclass built by hand is checked exactly like one loaded from a file.

:func:`build` turns a mapping into such a dataclass and collects *every*
problem (unknown key, missing key, wrong type, out-of-range value) with its
dotted key path, so that a :class:`~auxhil.errors.ConfigError` can list them
all at once.  A parameter file names every value; the only defaults are
those a dataclass field declares itself (optional switches such as a
mapping row's ``unit_ok``), so that files written before the key existed
keep their meaning.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import types
import typing
from collections.abc import Mapping
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

from auxhil.errors import ConfigError
from auxhil.safeyaml import quote

T = TypeVar("T")

#: largest moment of inertia of a belt-driven device's rotor and pulley, kg m^2 (physical range: a 150 A
#: alternator's rotor and fan ~2.5e-3, an AC clutch pulley ~3e-3; 0.1 is a 5 kg disc of 400 mm, no auxiliary)
MAX_ROTOR_INERTIA_KG_M2 = 0.1


class ParameterError(ConfigError):
    """Raised by ``__post_init__`` checks of a parameter dataclass.

    ``pairs`` holds ``(field, message)`` pairs, so that :func:`build_into` can
    prefix each field with the section's key path; ``problems`` holds the same
    as ``"field: message"`` lines, like every :class:`ConfigError`.
    """

    def __init__(self, pairs: list[tuple[str, str]]) -> None:
        self.pairs: tuple[tuple[str, str], ...] = tuple(pairs)
        super().__init__(f"{k}: {m}" for k, m in self.pairs)


class Checks:
    """Collects range problems of one dataclass instance, then raises them together.

    Use inside ``__post_init__``::

        c = Checks(self)
        c.positive("inertia_kg_m2")
        c.in_range("efficiency", 0.0, 1.0, low_open=True)
        c.done()
    """

    def __init__(self, obj: object) -> None:
        self._obj = obj
        self.problems: list[tuple[str, str]] = []

    def _get(self, name: str) -> Any:
        return getattr(self._obj, name)

    def check(self, name: str, ok: bool, expected: str) -> None:
        """Record ``expected ..., but got <value>`` for ``name`` unless ``ok``."""
        if not ok:
            self.problems.append((name, f"expected {expected}, but got {quote(self._get(name))}"))

    def finite(self, name: str) -> None:
        value = self._get(name)
        self.check(name, isinstance(value, (int, float)) and math.isfinite(value), "a finite number")

    def positive(self, name: str) -> None:
        value = self._get(name)
        self.check(name, _is_num(value) and math.isfinite(value) and value > 0, "a number > 0")

    def non_negative(self, name: str) -> None:
        value = self._get(name)
        self.check(name, _is_num(value) and math.isfinite(value) and value >= 0, "a number >= 0")

    def in_range(
        self,
        name: str,
        low: float,
        high: float,
        *,
        low_open: bool = False,
        high_open: bool = False,
    ) -> None:
        value = self._get(name)
        ok = _is_num(value) and math.isfinite(value)
        if ok:
            ok = (value > low if low_open else value >= low) and (
                value < high if high_open else value <= high
            )
        lo = "(" if low_open else "["
        hi = ")" if high_open else "]"
        self.check(name, ok, f"a number in {lo}{low}, {high}{hi}")

    def at_least(self, name: str, low: float) -> None:
        value = self._get(name)
        self.check(name, _is_num(value) and value >= low, f"a number >= {low}")

    def increasing(self, name: str, strict: bool = True) -> None:
        """A sequence of numbers that rises (strictly, unless ``strict`` is False)."""
        seq = self._get(name)
        pairs = itertools.pairwise(seq)
        ok = all((b > a) if strict else (b >= a) for a, b in pairs)
        self.check(name, ok, "strictly increasing values" if strict else "non-decreasing values")

    def done(self) -> None:
        if self.problems:
            raise ParameterError(self.problems)


def _is_num(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _type_name(tp: Any) -> str:
    origin = get_origin(tp)
    if tp is float:
        return "a number"
    if tp is int:
        return "an integer"
    if tp is bool:
        return "true or false"
    if tp is str:
        return "a string"
    if origin is Literal:
        return "one of " + ", ".join(repr(a) for a in get_args(tp))
    if origin is tuple:
        args = get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {_plural(args[0])}"
        return f"a list of {len(args)} items"
    if origin in (dict, Mapping, typing.Mapping):
        return "a mapping"
    if origin in (Union, types.UnionType):
        return " or ".join("null" if a is type(None) else _type_name(a) for a in get_args(tp))
    if dataclasses.is_dataclass(tp):
        return "a mapping"
    return str(tp)


def _plural(tp: Any) -> str:
    name = _type_name(tp)
    for article in ("a ", "an "):
        if name.startswith(article):
            return name[len(article) :] + "s"
    return name


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


#: scalar type -> test a YAML value must pass to be one
_SCALARS: dict[Any, Any] = {
    float: _is_num,
    int: _is_int,
    bool: lambda value: isinstance(value, bool),
    str: lambda value: isinstance(value, str),
}


def _refuse(tp: Any, value: Any, path: str, errors: list[str]) -> None:
    errors.append(f"{path}: expected {_type_name(tp)}, but got {quote(value)}")


def _convert(tp: Any, value: Any, path: str, errors: list[str]) -> Any:
    """Convert ``value`` to the annotated type ``tp``; append problems to ``errors``."""
    if tp is Any:
        return value
    scalar = _SCALARS.get(tp)
    if scalar is not None:
        if scalar(value):
            return float(value) if tp is float else value
        return _refuse(tp, value, path, errors)
    origin = get_origin(tp)
    if origin is Literal:
        args = get_args(tp)
        if value in args and type(value) in {type(a) for a in args}:
            return value
        return _refuse(tp, value, path, errors)
    if origin in (Union, types.UnionType):
        return _convert_union(tp, value, path, errors)
    if origin is tuple:
        return _convert_tuple(tp, value, path, errors)
    if origin in (dict, Mapping, typing.Mapping):
        return _convert_mapping(tp, value, path, errors)
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return build_into(tp, value, path, errors)
    raise TypeError(f"{path}: unsupported parameter type {tp!r}")


def _convert_union(tp: Any, value: Any, path: str, errors: list[str]) -> Any:
    """The first member of ``tp`` that takes ``value`` without a problem (``None`` for an optional)."""
    args = get_args(tp)
    if value is None:
        return None if type(None) in args else _refuse(tp, value, path, errors)
    others = [a for a in args if a is not type(None)]
    if len(others) == 1:  # ``X | None``: X's own problems, with their key paths (a nested section's field)
        return _convert(others[0], value, path, errors)
    for arg in args:
        if arg is type(None):
            continue
        trial: list[str] = []
        converted = _convert(arg, value, path, trial)
        if not trial:
            return converted
    return _refuse(tp, value, path, errors)


def _convert_tuple(tp: Any, value: Any, path: str, errors: list[str]) -> Any:
    """``tuple[X, ...]`` of any length, or ``tuple[X, Y]`` of exactly its length, from a list."""
    args = get_args(tp)
    if not isinstance(value, (list, tuple)):
        return _refuse(tp, value, path, errors)
    if len(args) == 2 and args[1] is Ellipsis:
        return tuple(_convert(args[0], v, f"{path}[{i}]", errors) for i, v in enumerate(value))
    if len(value) != len(args):
        return _refuse(tp, value, path, errors)
    return tuple(_convert(a, v, f"{path}[{i}]", errors) for i, (a, v) in enumerate(zip(args, value)))


def _convert_mapping(tp: Any, value: Any, path: str, errors: list[str]) -> Any:
    """A read-only mapping with every key and value converted."""
    key_tp, val_tp = get_args(tp)
    if not isinstance(value, Mapping):
        return _refuse(tp, value, path, errors)
    out = {}
    for k, v in value.items():
        kk = _convert(key_tp, k, f"{path}.{k}", errors)
        out[kk] = _convert(val_tp, v, f"{path}.{k}", errors)
    return types.MappingProxyType(out)


def _has_default(f: dataclasses.Field[Any]) -> bool:
    return f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING


#: dataclass -> (its resolved field types, its init fields by name): a class's shape never changes, and
#: resolving the string annotations is most of a parameter check (every start-up checks the file twice)
_SHAPES: dict[type, tuple[dict[str, Any], dict[str, dataclasses.Field[Any]]]] = {}


def _shape(cls: type) -> tuple[dict[str, Any], dict[str, dataclasses.Field[Any]]]:
    shape = _SHAPES.get(cls)
    if shape is None:
        fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
        shape = _SHAPES[cls] = (get_type_hints(cls), fields)
    return shape


def build_into(cls: type[T], data: Any, path: str, errors: list[str]) -> T | None:
    """Build dataclass ``cls`` from ``data``, appending every problem to ``errors``.

    Returns ``None`` when anything was wrong (the problems say what).
    """
    where = path or "<top level>"
    if not isinstance(data, Mapping):
        errors.append(f"{where}: expected a mapping, but got {quote(data)}")
        return None
    hints, fields = _shape(cls)
    before = len(errors)
    prefix = f"{path}." if path else ""
    for key in data:
        if key not in fields:
            known = ", ".join(sorted(fields))
            errors.append(f"{prefix}{key}: expected one of the keys {known}, but got an unknown key")
    kwargs: dict[str, Any] = {}
    for name, fld in fields.items():
        if name not in data:
            if _has_default(fld):  # an optional key: the dataclass's default
                continue
            errors.append(f"{prefix}{name}: expected {_type_name(hints[name])}, but the key is missing")
            continue
        kwargs[name] = _convert(hints[name], data[name], f"{prefix}{name}", errors)
    if len(errors) > before:
        return None
    try:
        return cls(**kwargs)
    except ParameterError as err:
        errors.extend(f"{prefix}{name}: {message}" for name, message in err.pairs)
        return None
