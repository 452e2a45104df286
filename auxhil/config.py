"""Loading and checking the parameter file (``config/default.yaml``).

The file is plain YAML (read within the limits of :mod:`auxhil.safeyaml`) with one mapping per section.
This module holds the generic machinery, a section registry and the two
cross-cutting sections ``runtime`` and ``inputs``; every other section is
registered by the package that defines it, when it is imported
(:func:`register_section`: ``auxhil.plant`` registers ``belt``,
``auxhil.runtime`` ``bus``, ``auxhil.bus`` ``mapping``, ``auxhil.devices``
every device's sections).  Importing ``auxhil`` imports them all, so every
section is known before any file is checked.  :func:`load_config` turns it into a frozen
:class:`Config` or raises one :class:`~auxhil.errors.ConfigError` that lists
every bad key path.  Dotted overrides (``pump.vanes=12``) are applied to the
raw data before checking, so an override is checked like a file value.
"""

from __future__ import annotations

import copy
import dataclasses
import logging
import math
import site
import sys
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal, TypeVar, cast

from auxhil.errors import ConfigError
from auxhil.params import Checks, build_into
from auxhil.safeyaml import load_file, load_text, quote
from auxhil.signals import INPUTS

if TYPE_CHECKING:
    from auxhil.plant.beltparams import BeltParams

LOG = logging.getLogger(__name__)

T = TypeVar("T")

def _data_root() -> Path:
    """Where ``config/`` and ``dbc/`` are: the source checkout, else ``<prefix>/share/auxhil``."""
    source = Path(__file__).resolve().parent.parent
    if (source / "config" / "default.yaml").is_file():
        return source
    for base in (sys.prefix, site.getuserbase(), sys.base_prefix):
        installed = Path(base) / "share" / "auxhil"
        if (installed / "config" / "default.yaml").is_file():
            return installed
    return source  # reading the file then fails with an error that names this path


#: the folder holding the shipped ``config/`` and ``dbc/``
DATA_ROOT = _data_root()
#: the parameter file shipped with auxhil
DEFAULT_CONFIG = DATA_ROOT / "config" / "default.yaml"


@dataclass(frozen=True)
class RuntimeParams:
    #: real-time frame, s (thesis 5.2: the dSPACE step of 1.6 ms); range [1e-5, 1]
    frame_s: float
    #: default step of the high-resolution (mil) fidelity, s; range [1e-7, 1e-2]
    mil_step_s: float
    #: what an overrun (frame ending after the next deadline) leads to: skip missed frames, or stop
    overrun_policy: Literal["skip", "stop"]
    #: busy-wait this long before each deadline instead of sleeping, s (0 = sleep only); range [0, 0.01]
    spin_s: float
    #: wake this long before each deadline, rehearse the plant step on scratch results (warm caches)
    #: and busy-wait the rest, s (0 = no warm-up); see ``auxhil.runtime.loop``; range [0, 0.01]
    warmup_s: float
    #: SCHED_FIFO priority of the daemon, 1..99; 0 = normal scheduling; range [0, 99]
    realtime_priority: int
    #: CPUs the daemon is pinned to; empty = all; range [0, 8191]
    cpu_affinity: tuple[int, ...]
    #: mlockall(MCL_CURRENT | MCL_FUTURE) so that no page fault hits a frame
    lock_memory: bool
    #: gc.freeze() after start-up, automatic collection off, young generations collected between frames
    gc_freeze: bool
    #: frame statistics logged every, s (0 = only on exit); range [0, 86400]
    stats_interval_s: float
    #: one-line live status on stderr every, s (0 = none); range [0, 86400]
    status_interval_s: float
    #: most overruns per status interval for the loop to count as healthy (STATUS=, status line), count
    #: range [0, 1000000] (config/default.yaml gives its source)
    watchdog_max_overruns: int
    #: also withhold sd_notify WATCHDOG=1 while unhealthy (default false: the watchdog means liveness)
    watchdog_strict: bool
    #: plant steps a frame may take when simulated time is behind the wall-clock grid after skipped
    #: frames, count (1 = never catch up: simulated time falls behind by one frame per skipped frame); range [1, 16]
    catchup_max_steps: int
    #: behind by more than this after a stall, simulated time jumps to the wall clock instead, s; range [0, 3600]
    resync_after_s: float

    def __post_init__(self) -> None:
        c = Checks(self)
        c.in_range("frame_s", 1e-5, 1.0)
        c.in_range("mil_step_s", 1e-7, 1e-2)
        c.in_range("spin_s", 0.0, 0.01)
        c.check("spin_s", self.spin_s < self.frame_s, "less than frame_s")
        c.in_range("warmup_s", 0.0, 0.01)
        c.check("warmup_s", self.warmup_s < 0.5 * self.frame_s, "less than half of frame_s")
        c.in_range("realtime_priority", 0, 99)
        c.check("cpu_affinity", all(isinstance(v, int) and 0 <= v <= 8191 for v in self.cpu_affinity),
                "CPU numbers in [0, 8191]")
        c.in_range("stats_interval_s", 0.0, 86400.0)
        c.in_range("status_interval_s", 0.0, 86400.0)
        c.in_range("watchdog_max_overruns", 0, 1_000_000)
        c.in_range("catchup_max_steps", 1, 16)
        c.in_range("resync_after_s", 0.0, 3600.0)
        c.done()


@dataclass(frozen=True)
class InputParams:
    """Value of every plant input when nothing (scenario, bus) sets it."""

    #: crankshaft speed, rpm
    engine_speed_rpm: float
    #: engine torque (belt torque mode), Nm
    engine_torque_nm: float
    #: electrical consumers' demand, W
    electrical_load_w: float
    #: LIN target voltage, V
    alternator_setpoint_v: float
    #: LIN load-response-control ramp, s (0 = off)
    alternator_lrc_s: float
    #: LIN excitation current limit, A
    alternator_exc_limit_a: float
    #: LIN load-response-control cut-off, alternator rotor rpm
    alternator_lrc_cutoff_rpm: float
    #: compressor clutch, 0/1
    ac_clutch: float
    #: compressor control-valve duty, 0..1
    ac_duty: float
    #: cooling demand (internal control), 0..1
    ac_cooling_demand: float
    #: steering pump valve duty, 0..1 (1 = closed)
    pump_valve_duty: float
    #: driver's steering torque, Nm
    steering_torque_nm: float
    #: compressor mean-torque limit, Nm; null = no limit
    ac_torque_limit_nm: float | None
    #: time since the last LIN master frame, s (0 = fresh; the daemon sets it)
    alternator_lin_age_s: float
    #: air temperature around the alternator, C (optional: files without it get a 25 C under-hood air)
    underhood_temp_c: float = 25.0

    def __post_init__(self) -> None:
        c = Checks(self)
        for name, sig in INPUTS.items():
            value = getattr(self, name)
            if value is None:
                continue
            c.in_range(name, sig.minimum, sig.maximum) if math.isfinite(sig.maximum) else c.at_least(
                name, sig.minimum
            )
        c.done()

    def as_dict(self) -> dict[str, float]:
        """Every input as a float; a missing torque limit is ``inf``."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            out[f.name] = math.inf if value is None else float(value)
        return out


#: every section a parameter file must have: name -> parameter dataclass, in registration order
_SECTIONS: dict[str, type] = {}


def register_section(name: str, cls: type) -> None:
    """Make ``name`` a section every parameter file must have, checked as a ``cls``.

    Each package calls it at import for the sections it defines.  Registering
    the same class again is harmless; a second class for a name is refused.
    """
    known = _SECTIONS.get(name)
    if known is not None and (known.__module__, known.__qualname__) != (cls.__module__, cls.__qualname__):
        raise ConfigError(
            [f"{name}: expected one parameter class per section, but got {known.__qualname__} and {cls.__qualname__}"]
        )
    _SECTIONS[name] = cls


def all_sections() -> dict[str, type]:
    """Every section a parameter file must have: name -> parameter dataclass."""
    return dict(_SECTIONS)


register_section("runtime", RuntimeParams)
register_section("inputs", InputParams)


@dataclass(frozen=True)
class Config:
    """A checked parameter set.  Devices take their sections by name."""

    #: the real-time runtime
    runtime: RuntimeParams
    #: input defaults
    inputs: InputParams
    #: every section by name, the two above and ``belt`` included
    sections: Mapping[str, object]
    #: the raw (override-applied) data, kept so that overrides can be layered
    raw: Mapping[str, Any]
    #: where it came from, for messages
    source: str

    @property
    def belt(self) -> BeltParams:
        """The belt section (registered by ``auxhil.plant``)."""
        return cast("BeltParams", self.sections["belt"])

    def section(self, name: str, cls: type[T]) -> T:
        """The section ``name``, which must be a ``cls``."""
        value = self.sections[name]
        if not isinstance(value, cls):
            raise TypeError(f"expected section {name!r} to be {cls.__name__}, but got {type(value).__name__}")
        return value

    def with_overrides(self, overrides: Mapping[str, Any]) -> Config:
        """A new config with dotted overrides applied and everything re-checked."""
        return config_from_data(self.raw, overrides, source=self.source)


def parse_override(text: str) -> tuple[str, Any]:
    """``"pump.vanes=12"`` -> ``("pump.vanes", 12)``; the value is parsed as YAML."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise ConfigError([f"--set: expected KEY=VALUE such as pump.vanes=12, but got {quote(text)}"])
    return key.strip(), load_text(value, f"--set {key.strip()}")


def _optional_key(parts: list[str]) -> bool:
    """``section.key`` where the section's dataclass declares ``key`` with a default (a file may leave it out)."""
    cls = _SECTIONS.get(parts[0])
    if len(parts) != 2 or cls is None:
        return False
    return any(f.name == parts[1] and (f.default is not dataclasses.MISSING
                                       or f.default_factory is not dataclasses.MISSING) for f in fields(cls))


def apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> tuple[dict[str, Any], list[str]]:
    """Deep-copied ``data`` with dotted ``overrides`` set; problems for unknown paths."""
    out: dict[str, Any] = copy.deepcopy(dict(data))
    problems: list[str] = []
    for dotted, value in overrides.items():
        parts = dotted.split(".")
        node: Any = out
        for i, part in enumerate(parts[:-1]):
            if not isinstance(node, dict) or part not in node:
                problems.append(
                    f"{'.'.join(parts[: i + 1])}: expected an existing key to override, but got {quote(dotted)}"
                )
                break
            node = node[part]
        else:
            if not isinstance(node, dict) or (parts[-1] not in node and not _optional_key(parts)):
                problems.append(f"{dotted}: expected an existing key to override, but the key does not exist")
            else:
                node[parts[-1]] = value
    return out, problems


def config_from_data(
    data: Any,
    overrides: Mapping[str, Any] | None = None,
    source: str = "<data>",
) -> Config:
    """Check raw parameter data (a mapping of sections); raise one ConfigError."""
    if not isinstance(data, Mapping):
        raise ConfigError([f"<top level>: expected a mapping of sections, but got {quote(data)}"], source)
    problems: list[str] = []
    raw, override_problems = apply_overrides(data, overrides or {})
    problems.extend(override_problems)
    wanted = all_sections()
    for key in raw:
        if key not in wanted:
            problems.append(f"{key}: expected one of the sections {', '.join(wanted)}, but got an unknown section")
    sections: dict[str, object] = {}
    for name, cls in wanted.items():
        if name not in raw:
            problems.append(f"{name}: expected a section, but it is missing")
            continue
        built = build_into(cls, raw[name], name, problems)
        if built is not None:
            sections[name] = built
    if problems:
        raise ConfigError(problems, source)
    return Config(
        runtime=cast(RuntimeParams, sections["runtime"]),
        inputs=cast(InputParams, sections["inputs"]),
        sections=sections,
        raw=raw,
        source=source,
    )


def read_yaml(path: Path) -> Any:
    """A YAML file read within the limits of :mod:`auxhil.safeyaml`; any problem is a ConfigError."""
    return load_file(path)


#: top-level key of a parameter file that names the file it extends (``default`` = the shipped one)
EXTENDS_KEY = "extends"


def rebase_mapping_paths(mapping: Any, folder: Path) -> None:
    """Make the relative file paths of a base file's ``mapping`` absolute (they are relative to that file)."""
    if not isinstance(mapping, dict):
        return
    if isinstance(mapping.get("databases"), list):
        mapping["databases"] = [str((folder / d).resolve()) if isinstance(d, str) else d for d in mapping["databases"]]
    lin = mapping.get("lin")
    if isinstance(lin, dict) and isinstance(lin.get("ldf"), str):
        lin["ldf"] = str((folder / lin["ldf"]).resolve())


def read_config_data(path: Path, _depth: int = 0) -> Any:
    """A parameter file's data, with ``extends:`` resolved.

    ``extends: default`` (the shipped file) or ``extends: PATH`` (relative to
    this file) takes every section from that file; each section this file
    gives replaces the base's keys one by one (``bus: {channel: can1}``
    changes only the channel; ``mapping: {inputs: ...}`` replaces all the
    inputs).  The base's relative ``mapping.databases`` stay relative to the base.
    """
    data = read_yaml(path)
    if not isinstance(data, dict) or EXTENDS_KEY not in data:
        return data
    data = dict(data)
    ref = data.pop(EXTENDS_KEY)
    if not isinstance(ref, str) or not ref:
        raise ConfigError([f"{EXTENDS_KEY}: expected 'default' or a parameter file path, but got {ref!r}"], str(path))
    base_path = DEFAULT_CONFIG if ref == "default" else (path.parent / ref)
    if _depth > 8:
        raise ConfigError([f"{EXTENDS_KEY}: expected at most 8 files extending each other, but got more"], str(path))
    base = read_config_data(base_path, _depth + 1)
    if not isinstance(base, dict):
        raise ConfigError([f"{EXTENDS_KEY}: expected a parameter file, but {base_path} holds {base!r}"], str(path))
    base = copy.deepcopy(base)
    rebase_mapping_paths(base.get("mapping"), base_path.parent)
    for name, section in data.items():
        if isinstance(section, dict) and isinstance(base.get(name), dict):
            base[name] = {**base[name], **section}
        else:
            base[name] = section
    return base


def load_config(path: str | Path | None = None, overrides: Mapping[str, Any] | Iterable[str] | None = None) -> Config:
    """Load and check a parameter file (the shipped default when ``path`` is None).

    ``overrides`` is a mapping of dotted keys to values, or an iterable of
    ``KEY=VALUE`` strings as the CLI's ``--set`` gives them.
    """
    p = Path(path) if path is not None else DEFAULT_CONFIG
    data = read_config_data(p)
    if overrides is None:
        ov: Mapping[str, Any] = {}
    elif isinstance(overrides, Mapping):
        ov = overrides
    else:
        ov = dict(parse_override(o) for o in overrides)
    return config_from_data(data, ov, source=str(p))
