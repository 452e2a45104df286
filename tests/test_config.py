"""The parameter file: the default loads, every bad key is named at once, overrides apply."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from auxhil.bus.mapping import MappingParams
from auxhil.config import (
    DEFAULT_CONFIG,
    InputParams,
    RuntimeParams,
    all_sections,
    config_from_data,
    load_config,
    read_yaml,
    register_section,
)
from auxhil.devices import registry
from auxhil.errors import ConfigError
from auxhil.plant.beltparams import BeltParams
from auxhil.runtime.busparams import BusParams


def test_default_file_loads_with_every_section() -> None:
    cfg = load_config()
    assert set(cfg.sections) == set(all_sections())
    assert cfg.runtime.frame_s == 0.0016
    assert cfg.belt.mode == "speed"


def test_each_package_registers_its_own_sections() -> None:
    sections = all_sections()
    core = {"runtime": RuntimeParams, "inputs": InputParams, "belt": BeltParams, "bus": BusParams}
    core["mapping"] = MappingParams
    for name, cls in core.items():
        assert sections[name] is cls
    devices = {name: cls for spec in registry() for name, cls in spec.sections.items()}
    assert {"compressor", "alternator", "pump"} <= set(devices)
    assert {name: sections[name] for name in devices} == devices
    assert set(sections) == set(core) | set(devices)
    cfg = load_config()
    assert isinstance(cfg.belt, BeltParams)
    assert cfg.belt is cfg.sections["belt"]


def test_a_second_class_for_a_section_is_refused() -> None:
    @dataclasses.dataclass(frozen=True)
    class OtherBelt:
        length_m: float

    with pytest.raises(ConfigError, match="belt: expected one parameter class per section, but got BeltParams"):
        register_section("belt", OtherBelt)
    register_section("belt", BeltParams)  # the same class again is harmless
    assert all_sections()["belt"] is BeltParams


@pytest.mark.parametrize(
    "first", ["auxhil.config", "auxhil.params", "auxhil.plant.plant", "auxhil.bus.mapping", "auxhil.errors"]
)
def test_every_section_is_known_whatever_is_imported_first(first: str) -> None:
    """A fresh interpreter that imports one module loads the full file (no section is unknown)."""
    code = f"import {first}\nfrom auxhil.config import load_config\nprint(len(load_config().sections))"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stderr
    assert int(done.stdout) == len(all_sections())


def test_every_default_line_documents_unit_and_source() -> None:
    """Each value line carries a comment (unit and source) in config/default.yaml."""
    undocumented = []
    for n, line in enumerate(DEFAULT_CONFIG.read_text().splitlines(), 1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#") or stripped.startswith("- "):
            continue
        _key, _, value = stripped.partition(":")
        if value.strip() and "#" not in value:
            undocumented.append(f"{n}: {stripped}")
    assert undocumented == []


def test_every_kind_of_bad_key_in_one_message() -> None:
    data = read_yaml(DEFAULT_CONFIG)
    data["belt"]["mode"] = "chain"  # not one of the choices
    data["belt"]["colour"] = "black"  # unknown key
    del data["runtime"]["frame_s"]  # missing key
    data["belt"]["pump_speed_ratio"] = "two"  # wrong type
    data["belt"]["engine_inertia_kg_m2"] = -1.0  # out of range
    data["nonsense"] = {}  # unknown section
    with pytest.raises(ConfigError) as info:
        config_from_data(data, source="x.yaml")
    text = str(info.value)
    for path in ("belt.mode", "belt.colour", "runtime.frame_s", "belt.pump_speed_ratio", "nonsense"):
        assert f"{path}:" in text, path
    assert "expected one of 'speed', 'torque', but got 'chain'" in text
    assert "x.yaml" in text
    # the range problem shows once the type problems are gone
    data["belt"]["mode"] = "speed"
    data["belt"]["pump_speed_ratio"] = 2.0
    del data["belt"]["colour"]
    data["runtime"]["frame_s"] = 0.0016
    del data["nonsense"]
    expected = r"belt.engine_inertia_kg_m2: expected a number in \(0.0, 5.0\], but got -1.0"
    with pytest.raises(ConfigError, match=expected):
        config_from_data(data)


def test_overrides_apply_and_are_checked() -> None:
    cfg = load_config(overrides={"belt.mode": "torque", "runtime.frame_s": 0.001})
    assert cfg.belt.mode == "torque"
    assert cfg.runtime.frame_s == 0.001
    cfg2 = load_config(overrides=["belt.alternator_speed_ratio=2.5"])
    assert cfg2.belt.alternator_speed_ratio == 2.5
    with pytest.raises(ConfigError, match=r"belt.no_such_key: expected an existing key"):
        load_config(overrides={"belt.no_such_key": 1})
    with pytest.raises(ConfigError, match=r"belt.mode: expected one of"):
        load_config(overrides={"belt.mode": 3})


def test_missing_and_malformed_files_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="expected a readable file"):
        load_config(tmp_path / "nope.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("belt: [unclosed\n")
    with pytest.raises(ConfigError, match="expected valid YAML"):
        load_config(bad)


def test_yaml_is_loaded_safely(tmp_path: Path) -> None:
    evil = tmp_path / "evil.yaml"
    evil.write_text("runtime: !!python/object/apply:os.system ['true']\n")
    with pytest.raises(ConfigError, match="expected valid YAML"):
        load_config(evil)


def test_a_copy_of_the_default_file_elsewhere_loads(tmp_path: Path) -> None:
    data = yaml.safe_load(DEFAULT_CONFIG.read_text())
    p = tmp_path / "mine.yaml"
    p.write_text(yaml.safe_dump(data))
    assert load_config(p).source == str(p)


def test_a_file_extends_the_shipped_one_section_by_section(tmp_path: Path) -> None:
    mine = tmp_path / "mine.yaml"
    mine.write_text("extends: default\nbus: {channel: can1}\npump: {vanes: 12}\n", encoding="utf-8")
    cfg = load_config(mine)
    shipped = load_config()
    assert cfg.raw["bus"] == {**shipped.raw["bus"], "channel": "can1"}  # only the key given changes
    assert cfg.raw["pump"]["vanes"] == 12 and cfg.raw["pump"]["efficiency"] == shipped.raw["pump"]["efficiency"]
    # the shipped file's databases stay where they are, wherever the extending file lives
    assert all(Path(d).is_absolute() and Path(d).is_file() for d in cfg.raw["mapping"]["databases"])
    bad = tmp_path / "bad.yaml"
    bad.write_text("extends: 3\n", encoding="utf-8")
    with pytest.raises(ConfigError, match=r"extends: expected 'default' or a parameter file path, but got 3"):
        load_config(bad)
