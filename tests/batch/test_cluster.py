"""Batches on real Dask processes: a ``dask scheduler`` and two ``dask worker`` on 127.0.0.1 (random ports),
and the command's own LocalCluster."""

from __future__ import annotations

import csv
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml

distributed = pytest.importorskip("distributed")

from auxhil.batch import cluster  # noqa: E402
from auxhil.batch.results import ResultWriter, columns_for, read_rows  # noqa: E402
from auxhil.batch.sweep import load_sweep  # noqa: E402
from auxhil.batch.tasks import ConfigSpec, Task, TaskOptions, TaskOutcome, run_task  # noqa: E402
from auxhil.config import load_config  # noqa: E402

from .logs import write_measured_log  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
DASK = Path(sys.executable).with_name("dask")
SIGNALS = ("alt_current_a", "battery_voltage_v")
N_LOGS = 6


def _env() -> dict[str, str]:
    e = dict(os.environ)
    e["PYTHONPATH"] = str(ROOT) + os.pathsep + e.get("PYTHONPATH", "")
    return e


@dataclass
class DaskCluster:
    address: str
    scheduler_file: Path
    procs: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)

    def start_worker(self, name: str) -> None:
        self.procs[name] = subprocess.Popen(
            [str(DASK), "worker", "--scheduler-file", str(self.scheduler_file), "--host", "127.0.0.1",
             "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", name],
            env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def stop(self) -> None:
        """The workers first (a worker whose scheduler is gone waits to reconnect), then the scheduler."""
        order = [p for name, p in self.procs.items() if name != "scheduler"]
        order += [p for name, p in self.procs.items() if name == "scheduler"]
        for proc in order:
            if proc.poll() is None:
                proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[DaskCluster]:
    """A real scheduler and two workers on 127.0.0.1, random ports; always torn down."""
    if not DASK.is_file():
        pytest.skip(f"the dask command of the distributed package is not at {DASK}")
    sched_file = tmp_path_factory.mktemp("dask") / "scheduler.json"
    sched = subprocess.Popen(
        [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file",
         str(sched_file)], env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    dc = DaskCluster("", sched_file, {"scheduler": sched})
    try:
        deadline = time.monotonic() + 60
        while not sched_file.is_file() or not sched_file.read_text().strip():
            if time.monotonic() > deadline or sched.poll() is not None:
                pytest.fail("dask scheduler did not start")
            time.sleep(0.1)
        dc.start_worker("w1")
        dc.start_worker("w2")
        with distributed.Client(scheduler_file=str(sched_file), timeout=30) as client:
            client.wait_for_workers(2, timeout=90)
            dc.address = client.scheduler.address
        assert dc.address.startswith("tcp://127.0.0.1:")
        yield dc
    finally:
        dc.stop()


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    folder = tmp_path_factory.mktemp("logs")
    return [write_measured_log(folder / f"drive{k}.blf", k, duration_s=0.8) for k in range(N_LOGS)]


def _auxhil(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "auxhil", *args], cwd=ROOT, env=_env(), capture_output=True,
                          text=True, timeout=240, check=False)


def _signal_args() -> list[str]:
    return [a for s in SIGNALS for a in ("--signal", s)]


def _single_validate(logs: list[Path], tmp_path: Path) -> dict[tuple[str, str], dict[str, str]]:
    """The rows of one plain ``auxhil validate`` run over the same logs."""
    scores = tmp_path / "single.csv"
    done = _auxhil("validate", *map(str, logs), *_signal_args(), "--csv", str(scores))
    assert done.returncode == 0, done.stderr
    return {(r["log"], r["signal"]): r for r in csv.DictReader(scores.open())}


def test_batch_on_a_dask_cluster_equals_single_validate_runs(dask_cluster: DaskCluster, logs: list[Path],
                                                             tmp_path: Path) -> None:
    bad = tmp_path / "broken.blf"
    bad.write_bytes(b"LOGG but not really")
    out = tmp_path / "out"
    done = _auxhil("batch", "validate", *map(str, logs), str(bad), "--out", str(out), "--scheduler",
                   dask_cluster.address, *_signal_args())
    assert done.returncode == 1, done.stderr  # one log failed; the batch finished
    assert "7 of 7 tasks (1 failed) on 2 workers" in done.stdout
    rows = read_rows(out / "results.parquet")
    assert len(rows) == N_LOGS * len(SIGNALS) + 1
    failed = [r for r in rows if r["status"] == "error"]
    assert len(failed) == 1 and failed[0]["log"] == str(bad) and str(bad) in failed[0]["error"]
    single = _single_validate(logs, tmp_path)
    ok = [r for r in rows if r["status"] == "ok"]
    assert {(r["log"], r["signal"]) for r in ok} == set(single)
    for r in ok:
        ref = single[(r["log"], r["signal"])]
        assert r["samples"] == int(ref["samples"]) and r["unit"] == ref["unit"]
        for col in ("mae", "mre", "max_error"):  # the CSV holds 9 significant digits
            assert r[col] == pytest.approx(float(ref[col]), rel=1e-8, abs=1e-12), (r["log"], col)
    with (out / "results.csv").open() as fh:
        assert len(list(csv.DictReader(fh))) == len(rows)


def test_sweep_on_the_cluster_scales_the_measurement(dask_cluster: DaskCluster, logs: list[Path],
                                                     tmp_path: Path) -> None:
    # log 0 measures the current exactly (to its 0.01 A quantisation); a measured factor of 2 doubles it,
    # so that |s - 2 s| / |2 s| = 1/2 at every sample: MRE 0.5
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump({
        "logs": [str(logs[0])],
        "grid": {"mapping.measured.alt_current_a.factor": [1.0, 2.0]},
        "options": {"signals": ["alt_current_a"]},
    }))
    sweep = load_sweep(path)
    writer = ResultWriter(tmp_path / "out", columns_for(sweep.kind, sweep.params))
    with distributed.Client(dask_cluster.address, timeout=30) as client:
        report = cluster.run_batch(client, sweep.tasks(), writer)
    rows = read_rows(writer.finish().parquet)
    assert report.done == 2 and report.errors == 0
    assert [(r["point"], r["mapping.measured.alt_current_a.factor"]) for r in rows] == [(0, 1.0), (1, 2.0)]
    assert rows[0]["mre"] < 1e-3
    assert rows[1]["mre"] == pytest.approx(0.5, abs=2e-3)


def test_a_scenario_sweep_runs_in_chunks_on_the_cluster(dask_cluster: DaskCluster, tmp_path: Path) -> None:
    # six points of a hil scenario: two chunk tasks of three points, each stepped as one vector plant on a
    # worker; every point's rows equal its single-plant task's (tests/batch/test_vector.py holds the tolerance)
    (tmp_path / "idle.yaml").write_text(yaml.safe_dump({"duration_s": 0.05, "inputs": {"electrical_load_w": 900}}))
    path = tmp_path / "sweep.yaml"
    path.write_text(yaml.safe_dump({"scenarios": ["idle.yaml"],
                                    "grid": {"inputs.engine_speed_rpm": [800.0, 1500.0, 2200.0, 2900.0, 3600.0,
                                                                         4300.0]}}))
    sweep = load_sweep(path)
    units = sweep.tasks()
    writer = ResultWriter(tmp_path / "out", columns_for(sweep.kind, sweep.params))
    with distributed.Client(dask_cluster.address, timeout=30) as client:
        report = cluster.run_batch(client, units, writer)
    rows = read_rows(writer.finish().parquet)
    assert len(units) == 2 and report.done == 2 and report.errors == 0
    singles = [r for t in sweep.singles() for r in run_task(t).rows]
    assert [(r["point"], r["signal"]) for r in rows] == [(r["point"], r["signal"]) for r in singles]
    for r, q in zip(rows, singles):
        assert r["mean"] == pytest.approx(q["mean"], rel=1e-12, abs=1e-9), (r["point"], r["signal"])


def test_a_worker_killed_mid_batch_loses_no_row(dask_cluster: DaskCluster, logs: list[Path],
                                                tmp_path: Path) -> None:
    spec = ConfigSpec.of(load_config())
    opts = TaskOptions(signals=SIGNALS)
    tasks = [Task(i, "validate", str(logs[i % N_LOGS]), spec, opts) for i in range(2 * N_LOGS)]
    killed: list[str] = []
    with distributed.Client(dask_cluster.address, timeout=30) as client:
        client.wait_for_workers(2, timeout=60)
        names = {addr: info["name"] for addr, info in client.scheduler_info(n_workers=-1)["workers"].items()}

        def kill_a_busy_worker(_outcome: TaskOutcome) -> None:
            if killed:
                return
            busy = [addr for addr, keys in client.processing().items() if keys]
            assert busy, "expected a worker with tasks in progress"
            name = str(names[busy[0]])
            dask_cluster.procs[name].send_signal(signal.SIGKILL)
            killed.append(name)

        writer = ResultWriter(tmp_path, columns_for("validate"))
        report = cluster.run_batch(client, tasks, writer, retries=2, on_outcome=kill_a_busy_worker)
        writer.finish()
    assert killed and dask_cluster.procs[killed[0]].wait(timeout=10) == -signal.SIGKILL
    assert report.done == len(tasks) and report.errors == 0 and not report.interrupted
    rows = writer.rows
    assert writer.tasks_done() == set(range(len(tasks)))
    assert len(rows) == len(tasks) * len(SIGNALS) and all(r["status"] == "ok" for r in rows)
    by_log: dict[tuple[str, str], float] = {}
    for r in rows:  # every repeat of a log scored the same, whichever worker ran it
        assert by_log.setdefault((r["log"], r["signal"]), r["mae"]) == r["mae"]


def test_local_cluster_default_binds_loopback_and_runs_a_batch(logs: list[Path], tmp_path: Path) -> None:
    out = tmp_path / "out"
    done = _auxhil("-v", "batch", "replay", *map(str, logs[:2]), "--out", str(out), "--workers", "1", "--progress")
    assert done.returncode == 0, done.stderr
    assert "2/2 tasks" in done.stderr and "on 1 workers" in done.stdout
    up = next(line for line in done.stderr.splitlines() if "cluster up" in line)
    assert re.search(r"scheduler tcp://127\.0\.0\.1:\d+, dashboard http://127\.0\.0\.1:\d+/status, "
                     r"workers tcp://127\.0\.0\.1:\d+$", up), up
    rows = read_rows(out / "results.parquet")
    speed = [r for r in rows if r["signal"] == "engine_speed_rpm"]
    # log k: engine speed 800 + 100 k rpm for the whole 0.8 s (its step comes at the end)
    assert [r["mean"] for r in speed] == pytest.approx([800.0, 900.0], abs=0.5)
    assert (out / "summary.png").stat().st_size > 0


def test_ctrl_c_keeps_the_rows_finished(dask_cluster: DaskCluster, logs: list[Path], tmp_path: Path) -> None:
    out = tmp_path / "out"
    many = [str(p) for p in logs] * 20  # long enough that the interrupt lands mid-batch (a warm task is ~0.1 s)
    proc = subprocess.Popen([sys.executable, "-m", "auxhil", "batch", "validate", *many, "--out", str(out),
                             "--scheduler", dask_cluster.address, *_signal_args()],
                            cwd=ROOT, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    results = out / "results.csv"
    deadline = time.monotonic() + 120
    seen = 0
    while seen < 2 and time.monotonic() < deadline and proc.poll() is None:  # header and one row on disk
        seen = len(results.read_text().splitlines()) if results.is_file() else 0
        time.sleep(0.02)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted: kept the rows of the" in err
    rows = read_rows(out / "results.parquet")
    assert len(SIGNALS) <= len(rows) < len(many) * len(SIGNALS)
    assert all(r["status"] == "ok" for r in rows)
    with results.open() as fh:
        assert len(list(csv.DictReader(fh))) == len(rows)
