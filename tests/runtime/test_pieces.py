"""Pickles in pieces: the graph comes back equal (shared objects shared), cut into small pieces."""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass

import numpy as np
import pytest

from auxhil.config import load_config
from auxhil.plant.plant import build_plant
from auxhil.runtime import pieces
from auxhil.runtime.pieces import PIECE_ITEMS


@dataclass(frozen=True)
class _Map:
    g: tuple[tuple[float, ...], ...]
    name: str


def _grid(n: int, m: int) -> tuple[tuple[float, ...], ...]:
    return tuple(tuple(math.sin(i * m + j) for j in range(m)) for i in range(n))


def test_a_nested_graph_comes_back_equal_and_shared_objects_stay_shared() -> None:
    grid = _grid(200, 50)
    shared = _Map(grid, "shared")
    graph = {"a": shared, "b": [shared, shared], "grid": grid, "array": np.arange(1000.0), "small": (1, 2.5, "x")}
    got = pieces.loads(pieces.dumps(graph))
    assert got["a"] == shared and got["grid"] == grid and got["small"] == (1, 2.5, "x")
    np.testing.assert_array_equal(got["array"], graph["array"])
    assert got["a"] is got["b"][0] is got["b"][1]  # one object, as in the original
    assert got["a"].g is got["grid"]


def test_no_piece_holds_more_than_one_row_of_a_large_grid() -> None:
    grid = _grid(200, 50)
    cut = pieces.dumps(_Map(grid, "m"))
    # 200 rows of 50 floats, the grid of 200 references, the instance and its attributes: each its own piece
    assert len(cut) == 200 + 3
    row_bytes = len(pickle.dumps(grid[0], protocol=pickle.HIGHEST_PROTOCOL))
    assert max(len(p) for p in cut) <= 2 * row_bytes  # none holds more than about one row
    assert pieces.loads(cut).g == grid


class _Node:
    def __init__(self) -> None:
        self.children: list[_Node] = []
        self.parent: _Node | None = None


def test_a_cycle_through_an_instance_goes_as_one_piece() -> None:
    root = _Node()
    child = _Node()
    child.parent = root
    root.children.append(child)
    cut = pieces.dumps(root)
    assert len(cut) == 1
    got = pieces.loads(cut)
    assert got.children[0].parent is got


def test_a_plant_with_a_large_bridge_map_steps_exactly_like_the_original() -> None:
    config = load_config(None, {"alternator.hil_map_points_a": 60, "alternator.hil_map_points_b": 15})
    plant = build_plant(config, "hil")
    cut = pieces.dumps((config, plant))
    assert len(cut) > 2 * 59  # the rows of the map's cells are pieces of their own
    bridge = plant.devices[1].bridge  # type: ignore[attr-defined]
    table = len(pickle.dumps(bridge.g, protocol=pickle.HIGHEST_PROTOCOL))
    assert table > 60 * 15 * 9  # 900 floats of 9 bytes each
    assert max(len(p) for p in cut) <= table + 16  # the largest piece: one table of the map (G or H, 60 x 15)
    config2, copy = pieces.loads(cut)
    assert copy.config is config2
    u = {"engine_speed_rpm": 2500.0, "ac_clutch": 1.0, "ac_duty": 0.6, "electrical_load_w": 1200.0}
    for _ in range(300):
        assert copy.step(u) == plant.step(u)  # bit for bit: the same floats in the same order


def test_joined_pieces_split_back_into_the_same_pieces_and_a_cut_string_is_refused() -> None:
    cut = pieces.dumps({"grid": [[float(i * j) for j in range(40)] for i in range(30)], "name": "x"})
    joined = pieces.join(cut)
    assert pieces.split(b"P" + joined, 1) == cut
    assert pieces.split(b"") == []
    for end in (3, len(joined) - 1):  # inside a length, inside the last piece
        with pytest.raises(pickle.UnpicklingError, match="but the data ends at"):
            pieces.split(joined[:end])


class _MadeState:
    """Pickles through a state made anew at each pickle, as the compiled build's classes do (``__getstate__``);
    without a ``__dict__`` it is no piece of its own, but its state is."""

    __slots__ = ("values",)

    def __init__(self, values: list[int] | None) -> None:
        self.values = values

    def __reduce__(self) -> tuple[type, tuple[None], dict[str, int]]:
        assert self.values is not None
        return (_MadeState, (None,), {f"v{i}": v for i, v in enumerate(self.values)})  # gone once pickled

    def __setstate__(self, state: dict[str, int]) -> None:
        self.values = list(state.values())


def test_a_state_made_for_the_pickle_is_not_mistaken_for_a_later_one() -> None:
    # each state is a piece of its own (PIECE_ITEMS keys); once freed, its id comes back for the next one
    objects = [_MadeState([k] * PIECE_ITEMS) for k in range(50)]
    back = pieces.loads(pieces.dumps(objects))
    assert [o.values for o in back] == [o.values for o in objects]
