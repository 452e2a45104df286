"""YAML limits: size, depth, aliases, expanded nodes; one line naming the source and the limit; short quotes."""

from __future__ import annotations

import datetime
import math
import time
from pathlib import Path

import pytest

from auxhil import safeyaml
from auxhil.config import load_config, parse_override, read_yaml
from auxhil.errors import ConfigError
from auxhil.safeyaml import MAX_ALIASES, MAX_BYTES, MAX_DEPTH, MAX_NODES, load_text, quote


def _bomb(levels: int = 9) -> str:
    """The billion-laughs document: each level is a list of 9 aliases of the previous one (9**levels leaves)."""
    lines = ["a0: &a0 [lol]"]
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def _one_line(err: ConfigError) -> str:
    text = str(err)
    assert "\n" not in text
    return text


def test_plain_documents_load_as_before() -> None:
    assert load_text("a: [1, 2, {b: c}]\nd: &x 3\ne: *x\n", "t") == {"a": [1, 2, {"b": "c"}], "d": 3, "e": 3}
    assert load_text("", "t") is None


def test_a_deep_document_is_refused_by_the_depth_limit_without_recursion_error() -> None:
    with pytest.raises(ConfigError) as info:
        load_text("x: " + "[" * 5000 + "]" * 5000, "deep.yaml")
    assert _one_line(info.value) == f"deep.yaml: expected collections nested at most {MAX_DEPTH} deep, but got deeper"
    assert load_text("x: " + "[" * (MAX_DEPTH - 2) + "]" * (MAX_DEPTH - 2), "ok.yaml") is not None


def test_an_alias_bomb_is_refused_by_the_expanded_node_count_quickly() -> None:
    text = _bomb()
    assert len(text) < 1000
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match=f"expected at most {MAX_NODES} nodes with aliases expanded"):
        load_text(text, "bomb.yaml")
    assert time.perf_counter() - t0 < 5.0  # (generous: it is milliseconds; without the limit it is gigabytes)


def test_too_many_aliases_are_refused() -> None:
    text = "a: &a 1\nb: [" + ", ".join(["*a"] * (MAX_ALIASES + 1)) + "]\n"
    with pytest.raises(ConfigError, match=f"expected at most {MAX_ALIASES} aliases"):
        load_text(text, "many.yaml")


def test_a_recursive_alias_is_refused() -> None:
    with pytest.raises(ConfigError, match="recursive alias"):
        load_text("a: &a [1, *a]\n", "rec.yaml")


def test_a_big_file_is_refused_by_its_size_before_it_is_read(tmp_path: Path) -> None:
    path = tmp_path / "big.yaml"
    with path.open("wb") as fh:  # sparse: 100 MB on paper, nothing to read
        fh.truncate(100 * 1024 * 1024)
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as info:
        read_yaml(path)
    assert time.perf_counter() - t0 < 1.0
    assert _one_line(info.value) == f"{path}: expected at most {MAX_BYTES} bytes of YAML, but got {100 * 1024 * 1024}"


def test_unreadable_and_binary_files_are_one_line(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="expected a readable file"):
        read_yaml(tmp_path / "missing.yaml")
    binary = tmp_path / "bin.yaml"
    binary.write_bytes(b"a: \xff\xfe\n")
    with pytest.raises(ConfigError, match=r"expected UTF-8 text, but got a byte 0xff at 3"):
        read_yaml(binary)


def test_set_values_have_the_same_limits() -> None:
    with pytest.raises(ConfigError, match=r"--set pump.vanes: expected collections nested"):
        parse_override("pump.vanes=" + "[" * 3000 + "]" * 3000)


def test_a_bad_value_is_quoted_in_at_most_80_characters(tmp_path: Path) -> None:
    path = tmp_path / "p.yaml"
    with pytest.raises(ConfigError) as info:
        load_config(None, {"pump.vanes": list(range(1_000_000))})
    message = str(info.value)
    assert "pump.vanes: expected an integer, but got [0, 1, 2" in message
    assert len(message) < 300
    path.write_text("x" * 10_000, encoding="utf-8")
    with pytest.raises(ConfigError) as info:
        load_config(path)
    assert len(str(info.value)) - len(str(path)) < 160  # the quoted value: at most 80 characters


def test_quote_bounds_huge_and_deep_values() -> None:
    deep: list[object] = []
    node = deep
    for _ in range(10_000):
        node.append([])
        node = node[0]  # type: ignore[assignment]
    assert len(quote(deep)) <= 80
    assert len(quote("y" * 10**6)) <= 80
    assert quote(12) == "12"


@pytest.mark.parametrize(("text", "value"), [("1e308", 1e308), ("1.0e308", 1e308), ("2E-3", 2e-3), ("-1e3", -1e3),
                                             (".5e3", 500.0), ("3.8e-4", 3.8e-4)])
def test_exponent_numbers_are_floats_as_in_yaml_1_2(text: str, value: float) -> None:
    """PyYAML's YAML 1.1 reads ``1e308`` as a string; a parameter file or ``--set`` means the number."""
    assert load_text(f"x: {text}", "t") == {"x": value}


def test_words_that_only_look_numeric_stay_strings() -> None:
    assert load_text("a: 1e\nb: x1e3\nc: e5\nd: '1e3'", "t") == {"a": "1e", "b": "x1e3", "c": "e5", "d": "1e3"}


def test_a_set_value_in_exponent_form_reaches_the_range_check() -> None:
    """``--set pump.inertia_kg_m2=1e308`` is refused by the inertia's range, not as "expected a number"."""
    with pytest.raises(ConfigError, match=r"pump\.inertia_kg_m2: expected a number in \[0\.0, 0\.1\], but got 1e\+308"):
        load_config(None, overrides=dict([parse_override("pump.inertia_kg_m2=1e308")]))


def _typed(value: object) -> object:
    """``value`` with every leaf replaced by (type name, value): equality that tells 1 from 1.0 and True."""
    if isinstance(value, dict):
        return {k: _typed(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_typed(v) for v in value]
    return (type(value).__name__, value)


def test_a_file_read_again_gives_its_data_from_the_store(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("AUXHIL_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "p.yaml"
    body = "a: &a {i: 1, f: 1.0, e: 1e-3, big: 1.0e308, t: true, n: null, s: '1.5', neg: -0.0}\nb: *a\nc: [1, 2.5, x]\n"
    path.write_text(body + "# padding\n" * (safeyaml.CACHE_MIN_BYTES // 10), encoding="utf-8")
    first = read_yaml(path)
    assert first["a"]["e"] == 1e-3 and first["b"] == first["a"]

    def parse(text: str, source: str) -> object:
        raise AssertionError("parsed again")

    monkeypatch.setattr(safeyaml, "load_text", parse)
    again = read_yaml(path)
    assert _typed(again) == _typed(first)  # the same types and values
    assert math.copysign(1.0, again["a"]["neg"]) == -1.0
    padding = "# padding\n" * (safeyaml.CACHE_MIN_BYTES // 10)
    path.write_text(body.replace("f: 1.0", "f: 2.0") + padding, encoding="utf-8")
    with pytest.raises(AssertionError, match="parsed again"):  # other bytes: parsed, not taken from the store
        read_yaml(path)


def test_data_json_would_change_is_parsed_at_every_read(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("AUXHIL_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "p.yaml"
    path.write_text("when: 2026-12-16\n1: one\nnan: .nan\n" + "# padding\n" * (safeyaml.CACHE_MIN_BYTES // 10),
                    encoding="utf-8")
    for _ in range(2):
        data = read_yaml(path)
        assert data["when"] == datetime.date(2026, 12, 16) and data[1] == "one" and math.isnan(data["nan"])
    assert not list((tmp_path / "cache").glob("yaml-data-*"))
