"""The optional compiled build (``setup.py``): what it compiles, how an install tells, and that it computes
exactly what its source computes.

The equality test runs only in the compiled build (CI builds it after the pure-Python run): it steps the
plant through shipped scenarios twice, once on the compiled modules and once on a copy of their source,
and compares every output bit for bit.
"""

from __future__ import annotations

import math
import os
import runpy
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from auxhil.cli import main
from auxhil.compiled import MODULES, build_name, compiled_modules, stale_modules
from auxhil.devices.alternator import stator
from auxhil.devices.compressor import kernel
from auxhil.signals import RAD_S_TO_RPM, RPM_TO_RAD_S

ROOT = Path(__file__).resolve().parent.parent

#: steps a shipped scenario and prints the outputs' SHA-256, their rows and where the plant's module came from
PROBE = textwrap.dedent("""
    import hashlib, sys
    from auxhil.scenario import load_scenario
    from auxhil.simulate import run
    import auxhil.plant.plant as module
    result = run(load_scenario(sys.argv[1]))
    print(hashlib.sha256(result.data.tobytes()).hexdigest(), result.data.shape[0], module.__file__)
""")


#: the constants written as literals for the compiled build, and the expressions whose values they are
LITERALS = {
    "kernel.PI": (kernel.PI, math.pi),
    "kernel.TWO_PI": (kernel.TWO_PI, 2.0 * math.pi),
    "stator.TWO_PI": (stator.TWO_PI, 2.0 * math.pi),
    "RAD_S_TO_RPM": (RAD_S_TO_RPM, 60.0 / (2.0 * math.pi)),
    "RPM_TO_RAD_S": (RPM_TO_RAD_S, 2.0 * math.pi / 60.0),
}


@pytest.mark.parametrize("name", LITERALS)
def test_the_constants_written_as_literals_are_the_values_they_stand_for(name: str) -> None:
    # a literal Final is inlined by the compiled build where it is imported; each must be, to the bit,
    # the expression it replaces, or the two builds (and the thesis' figures) would part
    literal, value = LITERALS[name]
    assert literal == value


def test_the_build_compiles_the_modules_the_package_names() -> None:
    setup = runpy.run_path(str(ROOT / "setup.py"), run_name="setup_read")  # not __main__: no setup()
    paths = setup["COMPILED"]
    assert paths == [name.replace(".", "/") + ".py" for name in MODULES]
    for path in paths:
        assert (ROOT / path).is_file(), path


def test_an_extension_beside_its_source_counts_as_compiled(tmp_path: Path) -> None:
    plant = tmp_path / "auxhil" / "plant"
    plant.mkdir(parents=True)
    (plant / "plant.py").write_text("", encoding="utf-8")
    assert compiled_modules(tmp_path) == ()
    (plant / "plant.cpython-311-x86_64-linux-gnu.so").write_bytes(b"")
    (plant / "coast.cpython-311-x86_64-linux-gnu.so").write_bytes(b"")  # not one the build compiles
    assert compiled_modules(tmp_path) == ("auxhil.plant.plant",)
    assert stale_modules(tmp_path) == ()
    os.utime(plant / "plant.py", (1e9, 2e9))  # the source edited after the build
    os.utime(plant / "plant.cpython-311-x86_64-linux-gnu.so", (1e9, 1e9))
    assert stale_modules(tmp_path) == ("auxhil.plant.plant",)


def test_version_names_the_build(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as end:
        main(["--version"])
    assert end.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("auxhil ") and f"({build_name()})" in out
    assert ("pure Python" in out) == (compiled_modules() == ())


#: the shipped drive (every device, hil), the compressor's internal control (hil), its mil sweep, the mil pump
SCENARIOS = ("drive_cycle.yaml", "compressor_closed_loop.yaml", "fig6_1_compressor.yaml", "fig6_4_pump.yaml")


@pytest.mark.skipif(not compiled_modules(), reason="the pure-Python build: nothing compiled to compare")
@pytest.mark.parametrize("name", SCENARIOS)
def test_the_compiled_plant_computes_what_its_source_does(tmp_path: Path, name: str) -> None:
    assert compiled_modules() == MODULES  # all or none: a partial build would mix two builds' classes
    source = tmp_path / "auxhil"
    shutil.copytree(ROOT / "auxhil", source, ignore=shutil.ignore_patterns("*.so", "*.pyd", "__pycache__"))
    for data in ("config", "dbc"):  # the shipped parameters and databases, found beside the package
        (tmp_path / data).symlink_to(ROOT / data)

    run = tmp_path / "run"  # the probes' folder: no package beside them (``-c`` puts it first on sys.path)
    run.mkdir()

    def probe(path: Path | None) -> list[str]:
        env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
        if path is not None:
            env["PYTHONPATH"] = str(path)
        scenario = str(ROOT / "config" / "scenarios" / name)
        out = subprocess.run([sys.executable, "-c", PROBE, scenario], capture_output=True,
                             text=True, timeout=300, env=env, cwd=run, check=False)
        assert out.returncode == 0, out.stderr
        return out.stdout.split()

    compiled, rows, origin = probe(None)
    plain, plain_rows, plain_origin = probe(tmp_path)
    assert origin.endswith((".so", ".pyd")) and plain_origin == str(source / "plant" / "plant.py")
    assert (compiled, rows) == (plain, plain_rows)
