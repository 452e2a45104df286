"""The files written while the plant runs are those written after it: the CSV byte for byte, the PNG pixel
for pixel; what the worker does not write is written by the run's own process."""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pytest

from auxhil import simwriter
from auxhil.errors import ModelError
from auxhil.scenario import Scenario, scenario_from_data
from auxhil.simplot import PlotFigure, reduced, write_plot
from auxhil.simulate import SimResult, csv_rows, run, write_csv
from auxhil.simwriter import SimOutputs

pytest.importorskip("matplotlib")
from matplotlib.image import imread


def _scenario(duration_s: float = 1.0) -> Scenario:
    return scenario_from_data({"duration_s": duration_s, "inputs": {
        "engine_speed_rpm": [[0, 800], [duration_s, 2400]], "ac_clutch": [[0, 0], [0.3, 0], [0.3, 1]],
        "electrical_load_w": [[0, 600], [0.5, 600], [0.5, 1800]]}})


def test_the_csv_text_is_numpys_savetxt_character_for_character() -> None:
    rng = np.random.default_rng(7)
    data = rng.normal(scale=1e3, size=(5000, 7))  # more rows than one formatted chunk
    data[0] = [np.nan, np.inf, -np.inf, -0.0, 5e-324, 1e300, 123456789.123]
    data[1, :3] = [1.0, 1 / 3, 2**53]
    expected = io.StringIO()
    np.savetxt(expected, data, delimiter=",", fmt="%.9g")
    assert "".join(csv_rows(data)) == expected.getvalue()
    assert "".join(csv_rows(data[:1])) == expected.getvalue().splitlines(keepends=True)[0]


def test_a_figure_drawn_empty_first_draws_the_same_pixels(tmp_path: Path) -> None:
    result = run(_scenario(0.5))
    write_plot(result, tmp_path / "once.png", title="t")
    figure = PlotFigure(result.columns, result.units, "t")
    figure.warm()
    figure.fill(reduced(result))
    figure.save(tmp_path / "warm.png")
    assert np.array_equal(imread(tmp_path / "once.png"), imread(tmp_path / "warm.png"))


def _reference(result: SimResult, tmp_path: Path) -> tuple[bytes, np.ndarray]:
    write_csv(result, tmp_path / "ref.csv")
    write_plot(result, tmp_path / "ref.png", title="drive")
    return (tmp_path / "ref.csv").read_bytes(), imread(tmp_path / "ref.png")


def test_the_worker_writes_the_files_written_after_the_run(tmp_path: Path) -> None:
    out = tmp_path / "out"
    with SimOutputs(out / "signals.csv", out / "signals.png", title="drive") as outputs:
        result = run(_scenario(), sink=outputs)
        assert outputs._worker is not None  # a plot: the worker draws it
        written = outputs.close(result)
    assert written == [out / "signals.csv", out / "signals.png"]
    csv, png = _reference(result, tmp_path)
    assert (out / "signals.csv").read_bytes() == csv
    assert np.array_equal(imread(out / "signals.png"), png)
    assert sorted(p.name for p in out.iterdir()) == ["signals.csv", "signals.png"]  # no part file left


def test_what_a_killed_worker_did_not_write_is_written_by_the_run(tmp_path: Path) -> None:
    out = tmp_path / "out"

    class Killing(SimOutputs):
        def filled(self, rows: int) -> None:
            self._worker.kill()
            self._worker.join()
            super().filled(rows)

    with Killing(out / "signals.csv", out / "signals.png", title="drive") as outputs:
        result = run(_scenario(), sink=outputs)
        outputs.close(result)
    csv, png = _reference(result, tmp_path)
    assert (out / "signals.csv").read_bytes() == csv
    assert np.array_equal(imread(out / "signals.png"), png)


def test_a_run_that_fails_leaves_no_worker_and_no_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "out"
    out.mkdir()
    scenario = _scenario()
    calls = {"n": 0}
    real_filled = SimOutputs.filled

    def failing(self: SimOutputs, rows: int) -> None:
        real_filled(self, rows)
        calls["n"] += 1
        raise ModelError(["engine: expected a finite speed, but got nan"])

    monkeypatch.setattr(SimOutputs, "filled", failing)
    with pytest.raises(ModelError), SimOutputs(out / "signals.csv", out / "signals.png") as outputs:
        run(scenario, sink=outputs)
    assert calls["n"] == 1
    assert not outputs._worker.is_alive()
    assert list(out.iterdir()) == []


def test_a_short_run_without_plot_writes_in_its_own_process(tmp_path: Path) -> None:
    with SimOutputs(tmp_path / "signals.csv") as outputs:
        result = run(_scenario(0.1), sink=outputs)
        assert outputs._worker is None  # fewer than WORKER_VALUES values
        outputs.close(result)
    assert len(result.data) * len(result.columns) < simwriter.WORKER_VALUES
    write_csv(result, tmp_path / "ref.csv")
    assert (tmp_path / "signals.csv").read_bytes() == (tmp_path / "ref.csv").read_bytes()
