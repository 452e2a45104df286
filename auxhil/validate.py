"""Validation against measurements (thesis 3.4): replay a log, compare with the signals it measured.

A log that holds the ECU's commands and also measured device quantities
(``mapping.measured``: for instance a logger's alternator current or a
torque estimate) is replayed offline (:func:`auxhil.replay.replay_log`); the
measured samples are decoded from the same frames.  For each measured
signal, with ``m_i`` the measured samples at their log times ``t_i`` and
``s_i`` the simulated output at ``t_i - shift`` (linear interpolation between
plant steps; ``shift`` is the time alignment, how much the measurement lags
the simulation):

* mean absolute error ``MAE = (1/N) sum |s_i - m_i|``,
* mean relative error ``MRE = (1/N') sum |s_i - m_i| / |m_i|`` over the N'
  samples with ``|m_i| >= floor`` (``floor`` = ``rel_floor`` x max |m|, so a
  measurement passing through zero does not divide by zero),
* the maximum absolute error and when it happened, and the mean error
  ``(1/N) sum (s_i - m_i)`` (bias).

Samples before the first or after the last simulated step are left out.
The alignment is given (``shift_s``) or found (``"auto"``): the shift on the
plant-step grid within ``±max_shift_s`` that minimises the sum over signals of
MAE divided by the measured signal's standard deviation.
"""

from __future__ import annotations

import csv
import logging
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import can
import numpy as np

from auxhil.bus.codec import Codec
from auxhil.bus.layout import FrameLayout, frame_key
from auxhil.bus.resolve import MeasuredSignal
from auxhil.config import Config
from auxhil.errors import ConfigError, LogError, MissingExtraError
from auxhil.plant.base import Fidelity
from auxhil.plant.plant import Plant, build_plant
from auxhil.replay import ReplayResult, replay_log
from auxhil.signals import OUTPUTS

LOG = logging.getLogger(__name__)


@dataclass(frozen=True)
class SignalScore:
    """The comparison of one measured signal with its simulation."""

    #: plant output name
    name: str
    #: its unit
    unit: str
    #: samples compared
    samples: int
    #: mean absolute error, in the unit
    mae: float
    #: mean relative error, 0..; NaN when no sample is above the floor
    mre: float
    #: samples used for the relative error
    rel_samples: int
    #: largest absolute error, in the unit
    max_error: float
    #: log time of the largest error, s since the first frame
    max_error_t_s: float
    #: mean signed error (simulated - measured), in the unit
    mean_error: float


@dataclass
class Validation:
    """Every signal's score for one log."""

    #: the log
    path: Path
    #: time alignment used, s (measurement lags the simulation by this)
    shift_s: float
    #: True when the shift was found automatically
    auto_shift: bool
    #: one per measured signal that had samples
    scores: list[SignalScore] = field(default_factory=list)
    #: measured signals without a single sample in the log
    missing: list[str] = field(default_factory=list)
    #: the replay behind it
    replay: ReplayResult | None = None
    #: measured samples: name -> (t_s, values)
    measured: dict[str, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    #: frames with a measured id left out because their kind (FD, length) does not match the database
    mismatched: int = 0


def score(
    name: str,
    t_meas: np.ndarray,
    meas: np.ndarray,
    t_sim: np.ndarray,
    sim: np.ndarray,
    shift_s: float = 0.0,
    rel_floor: float = 0.01,
    unit: str = "",
) -> SignalScore:
    """The scores of one signal; see the module doc for the definitions."""
    t_meas = np.asarray(t_meas, dtype=float)
    meas = np.asarray(meas, dtype=float)
    t_sim = np.asarray(t_sim, dtype=float)
    sim = np.asarray(sim, dtype=float)
    tau = t_meas - shift_s
    inside = (tau >= t_sim[0] - 1e-12) & (tau <= t_sim[-1] + 1e-12) & np.isfinite(meas)
    if not inside.any():
        nan = math.nan
        return SignalScore(name, unit, 0, nan, nan, 0, nan, nan, nan)
    m = meas[inside]
    s = np.interp(tau[inside], t_sim, sim)
    err = s - m
    abs_err = np.abs(err)
    floor = rel_floor * float(np.max(np.abs(m)))
    rel = np.abs(m) >= floor if floor > 0 else np.abs(m) > 0
    mre = float(np.mean(abs_err[rel] / np.abs(m[rel]))) if rel.any() else math.nan
    i = int(np.argmax(abs_err))
    return SignalScore(
        name=name,
        unit=unit,
        samples=int(m.size),
        mae=float(np.mean(abs_err)),
        mre=mre,
        rel_samples=int(np.count_nonzero(rel)),
        max_error=float(abs_err[i]),
        max_error_t_s=float(t_meas[inside][i]),
        mean_error=float(np.mean(err)),
    )


class _MeasuredTap:
    """Collects the measured signals from the frames a replay reads.

    A frame with a measured message's id whose kind does not match the
    database (CAN FD for a classic message, another length; the extended bit
    is part of the id) is another node's frame: counted in :attr:`mismatched`
    and left out, as the daemon's decoder does.
    """

    def __init__(self, measured: Sequence[MeasuredSignal]) -> None:
        by_key: dict[int, list[tuple[MeasuredSignal, FrameLayout, bool]]] = {}
        for m in measured:
            key = frame_key(m.message.frame_id, m.message.is_extended_frame)
            by_key.setdefault(key, []).append((m, FrameLayout(m.message, [m.signal]), bool(m.message.is_fd)))
        self._by_key = by_key
        self.samples: dict[str, tuple[list[float], list[float]]] = {m.output: ([], []) for m in measured}
        self.bad = 0
        #: frames left out because their kind does not match the database
        self.mismatched = 0

    def __call__(self, msg: can.Message, t: float) -> None:
        entries = self._by_key.get(frame_key(msg.arbitration_id, msg.is_extended_id))
        if entries is None or msg.is_error_frame or msg.is_remote_frame:
            return
        for m, layout, is_fd in entries:
            if (msg.is_fd and not is_fd) or len(msg.data) != layout.length:
                self.mismatched += 1
                continue
            try:
                value = layout.unpack(bytes(msg.data))[0] * m.factor
            except Exception:  # a measured frame that does not decode is counted, not fatal
                self.bad += 1
                continue
            ts, vs = self.samples[m.output]
            ts.append(t)
            vs.append(value)


def validate_log(
    path: str | Path,
    config: Config,
    *,
    shift_s: float | str = 0.0,
    max_shift_s: float = 0.5,
    rel_floor: float = 0.01,
    skip_bad: bool = False,
    signals: Sequence[str] | None = None,
    fidelity: Fidelity = "hil",
    channel_roles: Mapping[str, str] | None = None,
    plant: Plant | None = None,
) -> Validation:
    """Replay ``path`` and score every measured signal; see the module doc.

    ``plant``: a plant of ``config`` at ``fidelity`` kept between runs (reset by the replay).
    """
    if plant is None:
        plant = build_plant(config, fidelity)
    codec = Codec.from_config(config, plant.output_names)
    measured = [m for m in codec.measured if signals is None or m.output in signals]
    if signals is not None:
        unknown = [s for s in signals if s not in {m.output for m in codec.measured}]
        if unknown:
            known = ", ".join(m.output for m in codec.measured) or "none"
            raise ConfigError([f"--signal {u}: expected a measured signal of mapping.measured ({known}), but got {u!r}"
                               for u in unknown])
    if not measured:
        raise ConfigError(["mapping.measured: expected at least one measured signal to validate, but got none"])
    tap = _MeasuredTap(measured)
    result = replay_log(
        path, config, fidelity=fidelity, skip_bad=skip_bad, keep=True, on_frame=tap, channel_roles=channel_roles,
        plant=plant, codec=codec,
    )
    t_sim = result.column("time_s")
    series = {
        name: (np.asarray(ts, dtype=float), np.asarray(vs, dtype=float)) for name, (ts, vs) in tap.samples.items()
    }
    have = {k: v for k, v in series.items() if v[0].size}
    missing = [k for k, v in series.items() if not v[0].size]
    if not have:
        names = ", ".join(f"{m.output} ({m.message.name}.{m.signal})" for m in measured)
        raise LogError(f"{result.path}: expected measured frames of {names}, but the log holds none")
    if isinstance(shift_s, str):
        if shift_s != "auto":
            raise ConfigError([f"--shift: expected a number of seconds or 'auto', but got {shift_s!r}"])
        shift = _auto_shift(have, result, t_sim, max_shift_s)
        auto = True
    else:
        shift = float(shift_s)
        auto = False
    scores = [
        score(name, t, v, t_sim, result.column(name), shift, rel_floor, unit=_unit(name))
        for name, (t, v) in have.items()
    ]
    if tap.mismatched:
        LOG.warning("%s: %d frames with a measured message's id but another kind (FD, length) left out",
                    result.path, tap.mismatched)
    return Validation(result.path, shift, auto, scores, missing, result, have, tap.mismatched)


def _unit(name: str) -> str:
    return OUTPUTS[name].unit if name in OUTPUTS else ""


def _auto_shift(
    have: dict[str, tuple[np.ndarray, np.ndarray]], result: ReplayResult, t_sim: np.ndarray, max_shift_s: float
) -> float:
    h = float(t_sim[1] - t_sim[0]) if t_sim.size > 1 else 1.0
    n = int(max_shift_s / h)
    best = (math.inf, 0.0)
    for k in range(-n, n + 1):
        shift = k * h
        total = 0.0
        for name, (t, v) in have.items():
            spread = float(np.std(v)) or 1.0
            sc = score(name, t, v, t_sim, result.column(name), shift)
            if sc.samples == 0:
                total = math.inf
                break
            total += sc.mae / spread
        if total < best[0] - 1e-15:
            best = (total, shift)
    return best[1]


# -- reporting ---------------------------------------------------------------------

CSV_COLUMNS = ("log", "signal", "unit", "samples", "mae", "mre", "rel_samples", "max_error", "max_error_t_s",
               "mean_error", "shift_s")


def format_table(validations: Sequence[Validation]) -> str:
    """The scores as a fixed-width table."""
    head = (
        f"{'signal':<24} {'unit':<6} {'samples':>8} {'MAE':>11} {'MRE %':>8} {'max err':>11} {'at s':>9} "
        f"{'bias':>11}"
    )
    lines = []
    for v in validations:
        how = "auto" if v.auto_shift else "given"
        lines.append(f"{v.path}  (time alignment {v.shift_s * 1e3:+.1f} ms, {how})")
        lines.append(head)
        for s in v.scores:
            mre = f"{100 * s.mre:8.2f}" if math.isfinite(s.mre) else f"{'-':>8}"
            lines.append(
                f"{s.name:<24} {s.unit:<6} {s.samples:>8d} {s.mae:>11.4g} {mre} {s.max_error:>11.4g} "
                f"{s.max_error_t_s:>9.3f} {s.mean_error:>+11.4g}"
            )
        for name in v.missing:
            lines.append(f"{name:<24} (no measured samples in the log)")
        if v.mismatched:
            lines.append(f"left out {v.mismatched} frames of another kind (FD, length) with a measured id")
        if v.replay is not None and v.replay.skipped:
            lines.append(f"skipped {v.replay.skipped} bad records")
        lines.append("")
    return "\n".join(lines)


def write_scores_csv(validations: Sequence[Validation], path: str | Path) -> Path:
    """One row per log and signal (:data:`CSV_COLUMNS`)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    with p.open("w", encoding="utf-8", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(CSV_COLUMNS)
        for v in validations:
            for s in v.scores:
                w.writerow([str(v.path), s.name, s.unit, s.samples, f"{s.mae:.9g}", f"{s.mre:.9g}", s.rel_samples,
                            f"{s.max_error:.9g}", f"{s.max_error_t_s:.9g}", f"{s.mean_error:.9g}", f"{v.shift_s:.9g}"])
    return p


def write_plot(validation: Validation, path: str | Path) -> Path:
    """Measured against simulated, one panel per signal (needs the plot extra)."""
    try:
        import matplotlib  # noqa: PLC0415  (the optional plot extra)

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt  # noqa: PLC0415
    except ImportError as err:
        raise MissingExtraError("matplotlib", "plot") from err
    replay = validation.replay
    if replay is None or replay.data is None:
        raise ValueError("expected a validation with its replay data")
    t_sim = replay.column("time_s")
    n = len(validation.scores)
    fig, axes = plt.subplots(n, 1, figsize=(10, 2.6 * n), sharex=True, squeeze=False)
    for ax, s in zip(axes[:, 0], validation.scores):
        t, v = validation.measured[s.name]
        ax.plot(t, v, ".", ms=2, label="measured", color="tab:gray")
        ax.plot(t_sim + validation.shift_s, replay.column(s.name), "-", lw=1, label="simulated", color="tab:blue")
        ax.set_ylabel(f"{s.name} [{s.unit}]")
        ax.set_title(f"{s.name}: MAE {s.mae:.3g} {s.unit}, MRE {100 * s.mre:.2f} %", fontsize=9)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    axes[-1, 0].set_xlabel(f"time since the log's first frame [s] (alignment {validation.shift_s * 1e3:+.1f} ms)")
    fig.tight_layout()
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p
