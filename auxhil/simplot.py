"""The plot of an offline simulation: one panel per device present, labelled axes with units (plot extra).

:class:`PlotFigure` is the figure in two parts: its layout (panels, axes, titles, labels, legends and
empty lines), which needs only the outputs' names and units, and its data (:meth:`PlotFigure.fill`).
``auxhil simulate`` builds the layout and draws it once in a worker process while the plant runs
(:mod:`auxhil.simwriter`), so that what is left after the run is the draw of the data and the PNG;
:func:`write_plot` does both parts in one go.

Drawn on matplotlib's Agg canvas without pyplot (0.2 s less import) at the file's resolution (one draw:
``savefig`` would draw again), with fixed margins instead of ``tight_layout`` (one draw less) and fixed
title positions, and each line reduced to the minimum and maximum of each of :data:`PLOT_BUCKETS` time
buckets (:func:`envelope`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

from auxhil.errors import MissingExtraError
from auxhil.lazynumpy import np

#: plot panels: (title, left-axis signals, right-axis signals)
PANELS: tuple[tuple[str, tuple[str, ...], tuple[str, ...]], ...] = (
    ("Engine and belt", ("crank_load_torque_nm",), ("engine_speed_rpm",)),
    ("AC compressor", ("ac_torque_nm",), ("ac_swash_angle_deg",)),
    ("Alternator", ("alt_torque_nm",), ("alt_current_a", "battery_current_a")),
    ("Battery", ("battery_voltage_v",), ("battery_soc",)),
    ("Power steering pump", ("pump_torque_nm", "pump_static_torque_nm"), ("pump_pressure_bar",)),
)

#: points per line the plot keeps at most: two (a bucket's minimum and maximum) per bucket of
#: this many buckets, more than the figure's 1100 pixel columns, so the drawn envelope is the full data's
PLOT_BUCKETS = 1500
#: the PNG's resolution, dots per inch (10 in wide: 1100 pixels)
DPI = 110

_LEFT_COLORS = ("tab:blue", "tab:green", "tab:orange")
_RIGHT_COLORS = ("tab:red", "tab:purple")


class Columns(Protocol):
    """What the plot reads of a result: its columns (``time_s`` among them), their units, one column."""

    @property
    def columns(self) -> tuple[str, ...]: ...

    @property
    def units(self) -> tuple[str, ...]: ...

    def column(self, name: str) -> np.ndarray: ...


def envelope(t: np.ndarray, buckets: int) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """``keep(y) -> (t', y')``: per bucket of equal sample count, the samples at its minimum and maximum
    in time order (all samples when there are fewer than ``4 buckets``).  NaN stays visible (it is a minimum)."""
    n = len(t)
    k = n // buckets if buckets > 0 else 0
    if k < 2:
        return lambda y: (t, y)
    m = buckets * k

    def keep(y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        block = y[:m].reshape(buckets, k)
        lo = np.argmin(np.where(np.isnan(block), -np.inf, block), axis=1)
        hi = np.argmax(np.where(np.isnan(block), np.inf, block), axis=1)
        base = np.arange(buckets) * k
        idx = np.empty(2 * buckets, dtype=np.int64)
        idx[0::2] = base + np.minimum(lo, hi)
        idx[1::2] = base + np.maximum(lo, hi)
        idx = np.concatenate([idx, np.arange(m, n)])
        return t[idx], y[idx]

    return keep


def plotted(columns: Sequence[str]) -> tuple[str, ...]:
    """The outputs the plot draws, of ``columns``, in panel order."""
    return tuple(n for _, left, right in PANELS for n in (*left, *right) if n in columns)


def reduced(result: Columns) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Every plotted output of ``result`` as the (time, value) points its line keeps (:func:`envelope`)."""
    keep = envelope(result.column("time_s"), PLOT_BUCKETS)
    return {n: keep(result.column(n)) for n in plotted(result.columns)}


class PlotFigure:
    """The figure of ``columns`` (with their ``units``), its lines empty until :meth:`fill`."""

    def __init__(self, columns: Sequence[str], units: Sequence[str], title: str = "") -> None:
        try:
            from matplotlib.backends.backend_agg import FigureCanvasAgg  # noqa: PLC0415  (the optional plot extra)
            from matplotlib.figure import Figure  # noqa: PLC0415
        except ImportError as err:
            raise MissingExtraError("matplotlib", "plot") from err
        unit = dict(zip(columns, units))
        present = set(columns)
        panels = [(ttl, [n for n in left if n in present], [n for n in right if n in present])
                  for ttl, left, right in PANELS]
        panels = [p for p in panels if p[1] or p[2]]
        height = 2.6 * len(panels)
        self.figure: Any = Figure(figsize=(10, height), dpi=DPI)
        self.canvas: Any = FigureCanvasAgg(self.figure)
        top_in = 0.55 if title else 0.3
        self.figure.subplots_adjust(left=0.08, right=0.92, bottom=0.5 / height, top=1.0 - top_in / height,
                                    hspace=0.35)
        axes = self.figure.subplots(len(panels), 1, sharex=True, squeeze=False)
        #: output name -> (its line, its axes)
        self.lines: dict[str, tuple[Any, Any]] = {}
        self.axes: list[Any] = []
        for ax, (ttl, left, right) in zip(axes[:, 0], panels):
            self._axis(ax, left, unit, "-", _LEFT_COLORS)
            ax.set_title(ttl, fontsize=10, y=1.0)  # a fixed position: no tight bounding box of the ticks per draw
            ax.grid(True, alpha=0.3)
            if right:
                self._axis(ax.twinx(), right, unit, "--", _RIGHT_COLORS)
        axes[-1, 0].set_xlabel("time [s]")
        if title:
            self.figure.suptitle(title)

    def _axis(self, ax: Any, names: Sequence[str], unit: Mapping[str, str], style: str,
              colors: Sequence[str]) -> None:
        self.axes.append(ax)
        if not names:
            return
        for n, color in zip(names, colors):
            (line,) = ax.plot([], [], style, color=color, lw=0.8, label=n)
            self.lines[n] = (line, ax)
        units = sorted({unit[n] for n in names})
        ax.set_ylabel(" / ".join(names) + f" [{', '.join(units)}]", fontsize=8)
        ax.legend(loc="upper left" if style == "-" else "upper right", fontsize=7)

    def warm(self) -> None:
        """Draw the empty figure once: fonts, tick artists and text layouts are then ready for the data's draw."""
        self.canvas.draw()

    def fill(self, points: Mapping[str, tuple[np.ndarray, np.ndarray]]) -> None:
        """Give the lines their (time, value) points and scale every axis to them."""
        for name, (t, y) in points.items():
            if name in self.lines:
                self.lines[name][0].set_data(t, y)
        for ax in self.axes:
            ax.relim()
        for ax in self.axes:
            ax.autoscale_view()

    def save(self, path: str | Path) -> Path:
        """Draw and write the PNG."""
        from matplotlib.image import imsave  # noqa: PLC0415  (the optional plot extra, loaded by __init__)

        self.canvas.draw()
        p = Path(path)
        imsave(p, self.canvas.buffer_rgba(), format="png", origin="upper", dpi=DPI)
        return p


def write_plot(result: Columns, path: str | Path, title: str = "") -> Path:
    """One panel per device present, labelled axes with units (needs the plot extra)."""
    fig = PlotFigure(result.columns, result.units, title)
    fig.fill(reduced(result))
    return fig.save(path)
