"""``auxhil simulate SCENARIO --out DIR``: offline run, CSV and (plot extra) PNG."""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from auxhil.cli.files import check_writable_dir
from auxhil.cli.options import add_config_options
from auxhil.config import parse_override
from auxhil.errors import MissingExtraError
from auxhil.scenario import load_scenario
from auxhil.simulate import Progress, run, write_events

LOG = logging.getLogger(__name__)


def add_subparser(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="run a scenario offline and write signals.csv (and signals.png)",
        description="Run a scenario file offline, as fast as the machine allows.",
    )
    p.add_argument("scenario", type=Path, help="scenario YAML file, or the name of a shipped one (auxhil scenarios)")
    p.add_argument("--out", type=Path, required=True, help="output folder (created)")
    p.add_argument("--fidelity", choices=("hil", "mil"), help="override the scenario's fidelity")
    p.add_argument("--step", type=float, dest="step_s", help="base step in s (default: the fidelity's)")
    p.add_argument("--every", type=int, default=1, metavar="N", help="keep every N-th step in the CSV")
    add_config_options(p)
    p.add_argument("--no-plot", action="store_true", help="do not write signals.png")
    p.set_defaults(func=_run)


class _Bar:
    """A progress bar on stderr, shown only on a terminal and once a run lasts > 2 s."""

    def __init__(self) -> None:
        self.start = time.monotonic()
        self.shown = False
        self.enabled = sys.stderr.isatty()

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        elapsed = time.monotonic() - self.start
        if elapsed < 2.0 and done < total:
            return
        frac = done / total if total else 1.0
        bar = "#" * int(30 * frac)
        sys.stderr.write(f"\r[{bar:<30}] {100 * frac:5.1f} % {elapsed:6.1f} s")
        self.shown = True
        if done >= total:
            sys.stderr.write("\n")
        sys.stderr.flush()


def _run(args: argparse.Namespace) -> int:
    overrides = dict(parse_override(s) for s in args.set)
    scenario = load_scenario(args.scenario, overrides=overrides or None, config_path=args.config)
    check_writable_dir(args.out)  # before the run, not after its minutes
    # lazily: the worker's multiprocessing is for this subcommand only
    from auxhil.simwriter import SimOutputs

    bar: Progress = _Bar()
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    csv = out / "signals.csv"
    # the files are written by a worker process while the plant runs (auxhil.simwriter)
    with SimOutputs(csv, None if args.no_plot else out / "signals.png", title=args.scenario.stem) as outputs:
        result = run(scenario, fidelity=args.fidelity, step_s=args.step_s, every=args.every, progress=bar,
                     sink=outputs)
        write_events(result, out / "events.jsonl")
        try:
            outputs.close(result)
        except MissingExtraError as err:
            sys.stderr.write(f"no signals.png: {err} (or --no-plot)\n")
    LOG.info("wrote %s (%d rows)", csv, len(result.data))
    return 0
