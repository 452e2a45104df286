"""Parameter sweeps: a SWEEP file, its points (a grid or a Latin hypercube) and its tasks.

A SWEEP file (YAML) names the logs or the scenarios to run and the dotted
parameter keys to vary::

    logs: [drives/]             # log files or folders; or scenarios: [a.yaml, ...]
    run: validate               # with logs: validate (default) or replay
    config: base.yaml           # with logs: the base parameter file (default: the shipped one)
    set: {pump.efficiency: 0.85}  # fixed overrides on top of it
    grid:                       # every combination, the last key varying fastest ...
      alternator.stator_resistance_ohm: [0.02, 0.03]
      belt.engine_inertia_kg_m2: [0.15, 0.25]
    lhs:                        # ... or a Latin hypercube of N points
      points: 20
      seed: 0                   # default 0
      centered: false           # true: every point at the middle of its stratum
      params: {pump.efficiency: [0.8, 0.9]}   # [low, high]; two integers give integers
    options: {fidelity: hil, shift: 0, max_shift_s: 0.5, rel_floor: 0.01, signals: [...], skip_bad: false,
              chunk_points: 512}

Paths are relative to the SWEEP file.  Each task is one point on one log or
scenario; with scenarios each task simulates it and its rows are statistics
of the outputs (:mod:`auxhil.batch.tasks`).  A hil scenario without faults
has its points grouped into chunks of at most ``options.chunk_points`` (512;
1 = a task per point), each chunk one task that steps its points as one
vector plant (:mod:`auxhil.batch.vector`), with the same rows.  The file, and every point's
parameter set, is checked before anything runs: the first problem is refused
in one line that names its key path.

The Latin hypercube: each of the N strata ``[k/N, (k+1)/N)`` of every
parameter holds exactly one point.  It comes from ``scipy.stats.qmc`` when
scipy is installed (:data:`LHS_METHOD`), else from numpy's generator with the
same seed: each column a random permutation of the strata plus a uniform
offset inside each (the two give different, equally valid designs).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from auxhil.batch.tasks import ConfigSpec, Kind, Task, TaskOptions
from auxhil.batch.vector import CHUNK_POINTS, ChunkTask, chunk_tasks
from auxhil.config import Config, load_config, read_yaml
from auxhil.errors import ConfigError
from auxhil.replay import log_files
from auxhil.scenario import load_scenario

try:  # scipy is optional (the fit extra); numpy's generator stands in
    from scipy.stats import qmc
except ImportError:  # pragma: no cover - depends on the install
    qmc = None

#: which generator makes Latin hypercubes here
LHS_METHOD = "scipy.stats.qmc.LatinHypercube" if qmc is not None else "numpy permutations"

SWEEP_KEYS = ("logs", "scenarios", "run", "config", "set", "grid", "lhs", "options")
LHS_KEYS = ("points", "seed", "centered", "params")
OPTION_KEYS = ("fidelity", "shift", "max_shift_s", "rel_floor", "signals", "skip_bad", "chunk_points")


@dataclass(frozen=True)
class Sweep:
    """A checked SWEEP file."""

    source: str
    kind: Kind
    #: the logs or scenarios, resolved
    paths: tuple[Path, ...]
    #: the swept dotted keys, in file order
    params: tuple[str, ...]
    #: one mapping per point, key -> value
    points: tuple[dict[str, Any], ...]
    #: ``grid`` or ``lhs (<generator>)``
    design: str
    options: TaskOptions
    #: the base parameter set of logs (None with scenarios: each brings its own)
    base: ConfigSpec | None
    #: scenarios whose points run in chunks on the vector plant (hil, no faults)
    vector_paths: frozenset[Path] = frozenset()
    #: most points per chunk (1: a task per point)
    chunk_points: int = CHUNK_POINTS

    def tasks(self) -> list[Task | ChunkTask]:
        """What is submitted: :meth:`singles`, with the points of each :attr:`vector_paths` scenario in chunks."""
        singles = self.singles()
        if self.chunk_points <= 1 or not self.vector_paths:
            return list(singles)
        chunked = chunk_tasks([t for t in singles if Path(t.path) in self.vector_paths], self.chunk_points)
        rest: list[Task | ChunkTask] = [t for t in singles if Path(t.path) not in self.vector_paths]
        return [*chunked, *rest]

    def singles(self) -> list[Task]:
        """One task per point and log or scenario, point by point."""
        out: list[Task] = []
        for i, point in enumerate(self.points):
            items = tuple(point.items())
            for path in self.paths:
                config = self.base.with_point(point) if self.base is not None else None
                out.append(Task(len(out), self.kind, str(path), config, self.options, i, items))
        return out


def _refuse(problem: str, source: str) -> ConfigError:
    return ConfigError([problem], source)


def grid_points(grid: Mapping[str, Sequence[Any]]) -> list[dict[str, Any]]:
    """Every combination of the grid's values, the last key varying fastest."""
    keys = list(grid)
    return [dict(zip(keys, combo)) for combo in itertools.product(*(grid[k] for k in keys))]


def latin_hypercube(n: int, d: int, seed: int = 0, centered: bool = False, use_scipy: bool = True) -> np.ndarray:
    """``n`` points in ``[0, 1)^d``, one in each of the ``n`` strata of every dimension."""
    if use_scipy and qmc is not None:
        rng = np.random.default_rng(seed)
        try:
            sampler = qmc.LatinHypercube(d=d, scramble=not centered, rng=rng)
        except TypeError:  # scipy < 1.15 names it seed
            sampler = qmc.LatinHypercube(d=d, scramble=not centered, seed=rng)
        return np.asarray(sampler.random(n), dtype=float)
    rng = np.random.default_rng(seed)
    u = np.empty((n, d))
    for j in range(d):
        offset = np.full(n, 0.5) if centered else rng.random(n)
        u[:, j] = (rng.permutation(n) + offset) / n
    return u


def lhs_points(params: Mapping[str, tuple[float, float]], n: int, seed: int = 0, centered: bool = False,
               use_scipy: bool = True) -> list[dict[str, Any]]:
    """A Latin hypercube scaled to each key's ``[low, high]``; integer bounds give integers (equal strata)."""
    keys = list(params)
    u = latin_hypercube(n, len(keys), seed, centered, use_scipy)
    points: list[dict[str, Any]] = [{} for _ in range(n)]
    for j, key in enumerate(keys):
        low, high = params[key]
        for i in range(n):
            if isinstance(low, int) and isinstance(high, int):
                points[i][key] = min(high, low + int(u[i, j] * (high - low + 1)))
            else:
                points[i][key] = float(low + u[i, j] * (high - low))
    return points


def _is_num(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _paths(data: Mapping[str, Any], key: str, base_dir: Path, source: str) -> tuple[Path, ...]:
    value = data[key]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise _refuse(f"{key}: expected a non-empty list of paths, but got {value!r}", source)
    paths = [p if p.is_absolute() else base_dir / p for p in map(Path, value)]
    found = log_files(paths) if key == "logs" else paths
    for i, p in enumerate(found):
        if not p.is_file():
            raise _refuse(f"{key}[{i}]: expected an existing file, but got {str(p)!r}", source)
    if not found:
        raise _refuse(f"{key}: expected log files, but the folders hold none", source)
    return tuple(found)


def _grid(value: Any, source: str) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    if not isinstance(value, Mapping) or not value:
        raise _refuse(f"grid: expected a mapping of dotted keys to lists of values, but got {value!r}", source)
    for key, values in value.items():
        if not isinstance(values, list) or not values:
            raise _refuse(f"grid.{key}: expected a non-empty list of values, but got {values!r}", source)
    return tuple(value), grid_points(value)


def _lhs(value: Any, source: str) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    if not isinstance(value, Mapping):
        raise _refuse(f"lhs: expected a mapping with points and params, but got {value!r}", source)
    for key in value:
        if key not in LHS_KEYS:
            raise _refuse(f"lhs.{key}: expected one of {', '.join(LHS_KEYS)}, but got an unknown key", source)
    n = value.get("points")
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise _refuse(f"lhs.points: expected an integer >= 1, but got {n!r}", source)
    seed = value.get("seed", 0)
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise _refuse(f"lhs.seed: expected an integer >= 0, but got {seed!r}", source)
    centered = value.get("centered", False)
    if not isinstance(centered, bool):
        raise _refuse(f"lhs.centered: expected true or false, but got {centered!r}", source)
    params = value.get("params")
    if not isinstance(params, Mapping) or not params:
        raise _refuse(f"lhs.params: expected a mapping of dotted keys to [low, high], but got {params!r}", source)
    bounds: dict[str, tuple[float, float]] = {}
    for key, b in params.items():
        if not (isinstance(b, list) and len(b) == 2 and all(map(_is_num, b)) and b[0] < b[1]):
            raise _refuse(f"lhs.params.{key}: expected [low, high] with low < high, but got {b!r}", source)
        bounds[key] = (b[0], b[1])
    return tuple(bounds), lhs_points(bounds, n, seed, centered)


def _options(value: Any, kind: Kind, source: str) -> TaskOptions:
    if value is None:
        return TaskOptions(fidelity=None if kind == "simulate" else "hil")
    if not isinstance(value, Mapping):
        raise _refuse(f"options: expected a mapping, but got {value!r}", source)
    checks: dict[str, tuple[Any, str]] = {
        "fidelity": (lambda v: v in ("hil", "mil"), "hil or mil"),
        "shift": (lambda v: _is_num(v) or v == "auto", "a number of seconds or 'auto'"),
        "max_shift_s": (lambda v: _is_num(v) and v >= 0, "a number >= 0"),
        "rel_floor": (lambda v: _is_num(v) and 0 <= v < 1, "a number in [0, 1)"),
        "signals": (lambda v: isinstance(v, list) and all(isinstance(s, str) for s in v), "a list of output names"),
        "skip_bad": (lambda v: isinstance(v, bool), "true or false"),
        "chunk_points": (lambda v: isinstance(v, int) and not isinstance(v, bool) and v >= 1, "an integer >= 1"),
    }
    for key, v in value.items():
        if key not in checks:
            raise _refuse(f"options.{key}: expected one of {', '.join(OPTION_KEYS)}, but got an unknown key", source)
        ok, what = checks[key]
        if not ok(v):
            raise _refuse(f"options.{key}: expected {what}, but got {v!r}", source)
    signals = value.get("signals")
    return TaskOptions(
        fidelity=value.get("fidelity", None if kind == "simulate" else "hil"), skip_bad=value.get("skip_bad", False),
        shift=value.get("shift", 0.0), max_shift_s=value.get("max_shift_s", 0.5),
        rel_floor=value.get("rel_floor", 0.01), signals=tuple(signals) if signals is not None else None,
    )


def _check_points(config: Config, section: str, params: Sequence[str], points: Sequence[dict[str, Any]],
                  source: str, where: str = "") -> None:
    """Every point's parameter set checked as ``--set`` would check it; the first problem refused."""
    for i, point in enumerate(points):
        try:
            config.with_overrides(point)
        except ConfigError as err:
            problem = err.problems[0] if err.problems else str(err)
            key = next((k for k in params if problem.startswith(f"{k}:")), None)
            if key is not None:
                raise _refuse(f"{section}.{problem} (point {i}{where})", source) from err
            at = ", ".join(f"{k} = {v!r}" for k, v in point.items())
            raise _refuse(f"{section}: point {i}{where} ({at}): {problem}", source) from err


def _base_config(data: Mapping[str, Any], base_dir: Path, source: str) -> Config:
    cfg = data.get("config")
    if cfg is not None and not isinstance(cfg, str):
        raise _refuse(f"config: expected a path (string), but got {cfg!r}", source)
    fixed = data.get("set") or {}
    if not isinstance(fixed, Mapping):
        raise _refuse(f"set: expected a mapping of dotted keys to values, but got {fixed!r}", source)
    path = None if cfg is None else (Path(cfg) if Path(cfg).is_absolute() else base_dir / cfg)
    try:
        return load_config(path, dict(fixed))
    except ConfigError as err:
        problem = err.problems[0] if err.problems else str(err)
        raise _refuse(f"{'set' if fixed and path is None else 'config'}: {problem}", source) from err


def _kind(data: Mapping[str, Any], source: str) -> tuple[Kind, str]:
    has_logs, has_scen = "logs" in data, "scenarios" in data
    if has_logs == has_scen:
        raise _refuse("logs: expected either logs or scenarios to run, but got "
                      f"{'both' if has_logs else 'neither'}", source)
    run = data.get("run", "validate")
    if has_scen:
        for key in ("run", "config", "set"):
            if key in data:
                raise _refuse(f"{key}: expected no {key} with scenarios (each brings its parameters), "
                              f"but got {data[key]!r}", source)
        return "simulate", "scenarios"
    if run not in ("validate", "replay"):
        raise _refuse(f"run: expected validate or replay, but got {run!r}", source)
    return run, "logs"


def sweep_from_data(data: Any, source: str = "<sweep>", base_dir: Path | None = None) -> Sweep:
    """Check SWEEP data (see the module doc) and make its points; raise one one-line ConfigError."""
    base_dir = base_dir or Path.cwd()
    if not isinstance(data, Mapping):
        raise _refuse(f"<top level>: expected a mapping, but got {data!r}", source)
    for key in data:
        if key not in SWEEP_KEYS:
            raise _refuse(f"{key}: expected one of {', '.join(SWEEP_KEYS)}, but got an unknown key", source)
    kind, what = _kind(data, source)
    if ("grid" in data) == ("lhs" in data):
        raise _refuse(f"grid: expected either grid or lhs, but got {'both' if 'grid' in data else 'neither'}",
                      source)
    section = "grid" if "grid" in data else "lhs.params"
    params, points = _grid(data["grid"], source) if "grid" in data else _lhs(data["lhs"], source)
    design = "grid" if "grid" in data else f"lhs ({LHS_METHOD})"
    options = _options(data.get("options"), kind, source)
    paths = _paths(data, what, base_dir, source)
    base: ConfigSpec | None = None
    vector: set[Path] = set()
    if kind == "simulate":
        for j, path in enumerate(paths):
            try:
                scenario = load_scenario(path)
            except ConfigError as err:
                raise _refuse(f"scenarios[{j}]: {err}", source) from err
            _check_points(scenario.config, section, params, points, source, f", scenario {j}")
            if (options.fidelity or scenario.fidelity) == "hil" and not scenario.faults:
                vector.add(path)
    else:
        config = _base_config(data, base_dir, source)
        _check_points(config, section, params, points, source)
        base = ConfigSpec.of(config)  # its raw data holds the fixed overrides already
    chunk = (data.get("options") or {}).get("chunk_points", CHUNK_POINTS)
    return Sweep(source, kind, paths, params, tuple(points), design, options, base, frozenset(vector), chunk)


def load_sweep(path: str | Path) -> Sweep:
    """Load and check a SWEEP file."""
    p = Path(path)
    return sweep_from_data(read_yaml(p), source=str(p), base_dir=p.resolve().parent)
