"""Finger lookup tables: eq. (4) by KD-tree, eq. (3) order, hysteresis, the table file."""

from __future__ import annotations

import copy
import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mapping import lut_file
from mapping.default_lut import DEFAULT_LUT_PATH, DESCRIPTION, default_lookup, main
from mapping.finger_lut import (
    FingerLookup,
    HumanPosture,
    LutError,
    LutInputError,
    MappingState,
    PostureTable,
    map_glove_to_pulses,
)
from mapping.lut_file import LutFileError
from sim.hand_spec import ACTUATOR_NAMES

angles = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)


@st.composite
def table_and_query(draw: st.DrawFn) -> tuple[PostureTable, np.ndarray]:
    k = draw(st.integers(2, 40))
    pulses = draw(st.lists(st.integers(0, 3000), min_size=k, max_size=k, unique=True))
    postures = draw(st.lists(st.tuples(angles, angles, angles), min_size=k, max_size=k))
    query = np.array(draw(st.tuples(angles, angles, angles)))
    return PostureTable("index_flex", pulses, postures), query


@settings(max_examples=150, deadline=None, derandomize=True)
@given(table_and_query())
def test_eq4_kdtree_equals_brute_force_argmin(case: tuple[PostureTable, np.ndarray]) -> None:
    table, query = case
    k = table.nearest(query)
    distances = np.linalg.norm(table.postures - query, axis=1)
    assert distances[k] == pytest.approx(distances.min(), abs=1e-12)
    if np.sum(distances <= distances.min() + 1e-9) == 1:
        assert k == int(np.argmin(distances))


def test_map_returns_eq3_order() -> None:
    lut = default_lookup()
    assert tuple(t.actuator for t in lut.tables) == ACTUATOR_NAMES
    theta = np.zeros((5, 3))
    # Each finger at the posture of a distinct entry: u must list them thumb..pinky, yaw, roll.
    entries = (3, 7, 11, 19, 25)
    for f, k in enumerate(entries):
        theta[f] = lut.tables[f].postures[k]
    yaw, roll = lut.table("thumb_yaw"), lut.table("thumb_roll")
    posture = HumanPosture(theta, float(yaw.postures[5, 0]), float(roll.postures[29, 0]))
    u, state = map_glove_to_pulses(lut, posture)
    assert u == (300, 700, 1100, 1900, 2500, 250, 1450)
    assert all(isinstance(v, int) for v in u)
    assert state.indices == (*entries, 5, 29)


def test_default_thumb_yaw_follows_spread() -> None:
    lut = default_lookup()
    spread, adducted = HumanPosture(np.zeros((5, 3)), 0.87, 0.0), HumanPosture(np.zeros((5, 3)))
    assert map_glove_to_pulses(lut, spread)[0][5] == 0  # yaw 0 = spread sideways
    assert map_glove_to_pulses(lut, adducted)[0][5] == 1500


def test_accepts_glove_frame() -> None:
    from drivers.glove.glove import GloveFrame

    frame = GloveFrame(np.full((5, 3), 1.6), np.zeros(5), 0.0, frame_index=1, stamp=0.0)
    u, _ = map_glove_to_pulses(default_lookup(), frame)
    assert u[:5] == (3000, 3000, 3000, 3000, 3000)


def _boundary_table() -> PostureTable:
    return PostureTable("thumb_roll", [0, 100], [[0.0], [1.0]])


def test_hysteresis_prevents_chatter_on_a_boundary() -> None:
    table = _boundary_table()
    rng = np.random.default_rng(3)
    jitter = 0.5 + rng.uniform(-0.01, 0.01, size=200)  # noise around the midpoint
    plain = [table.nearest([x]) for x in jitter]
    assert 0 < sum(plain) < len(plain)  # without hysteresis the entry chatters
    k, chosen = None, []
    for x in jitter:
        k = table.nearest([x], previous=k, hysteresis=0.05)
        chosen.append(k)
    assert len(set(chosen)) == 1
    # A real move (more than the margin past the boundary) still switches.
    assert table.nearest([0.6], previous=0, hysteresis=0.05) == 1
    assert table.nearest([0.52], previous=0, hysteresis=0.05) == 0


def test_hysteresis_through_map_state() -> None:
    lut = default_lookup()
    yaw = lut.table("thumb_yaw")
    mid = float(yaw.postures[10:12, 0].mean())
    state = MappingState()
    seen = set()
    for delta in (1e-4, -1e-4) * 20:
        u, state = map_glove_to_pulses(
            lut, HumanPosture(np.zeros((5, 3)), mid + delta), state, hysteresis=0.01
        )
        seen.add(u[5])
    assert len(seen) == 1


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_input_is_rejected(bad: float) -> None:
    lut = default_lookup()
    theta = np.zeros((5, 3))
    theta[2, 1] = bad
    with pytest.raises(LutInputError, match="middle_flex.*not finite"):
        map_glove_to_pulses(lut, HumanPosture(theta))
    with pytest.raises(LutInputError, match="thumb_yaw"):
        map_glove_to_pulses(lut, HumanPosture(np.zeros((5, 3)), bad))
    with pytest.raises(LutInputError, match="thumb_roll"):
        map_glove_to_pulses(lut, HumanPosture(np.zeros((5, 3)), 0.0, bad))
    with pytest.raises(LutInputError, match="hysteresis"):
        map_glove_to_pulses(lut, HumanPosture(np.zeros((5, 3))), hysteresis=bad)


def test_malformed_inputs_and_tables() -> None:
    lut = default_lookup()
    with pytest.raises(LutInputError, match="shape"):
        map_glove_to_pulses(lut, HumanPosture(np.zeros((4, 3))))
    with pytest.raises(LutInputError, match="MappingState"):
        map_glove_to_pulses(lut, HumanPosture(np.zeros((5, 3))), MappingState((0,)))
    with pytest.raises(LutError, match="at least 2"):
        PostureTable("index_flex", [0], [[0.0, 0.0, 0.0]])
    with pytest.raises(LutError, match="outside"):
        PostureTable("thumb_yaw", [0, 1501], [0.0, 1.0])
    with pytest.raises(LutError, match="duplicate"):
        PostureTable("thumb_yaw", [5, 5], [0.0, 1.0])
    with pytest.raises(LutError, match="integers"):
        PostureTable("thumb_yaw", [0.5, 5], [0.0, 1.0])
    with pytest.raises(LutError, match="not finite"):
        PostureTable("thumb_yaw", [0, 5], [0.0, math.nan])
    with pytest.raises(LutError, match="shape"):
        PostureTable("index_flex", [0, 5], [0.0, 1.0])
    with pytest.raises(LutError, match="unknown actuator"):
        PostureTable("wrist", [0, 5], [0.0, 1.0])
    with pytest.raises(LutError, match="in this order"):
        FingerLookup(tuple(reversed(lut.tables)))


def test_file_round_trip(tmp_path: Path) -> None:
    lut = default_lookup()
    path = tmp_path / "lut.json"
    lut_file.dump(lut, path, "round trip")
    loaded = lut_file.load(path)
    assert loaded == lut
    assert loaded.hand_model == lut.hand_model
    assert lut_file.to_dict(loaded, "round trip") == json.loads(path.read_text())


def test_generator_reproduces_the_committed_asset(tmp_path: Path) -> None:
    out = tmp_path / "default.json"
    assert main(["--output", str(out)]) == 0
    assert out.read_text() == DEFAULT_LUT_PATH.read_text()
    assert lut_file.load(DEFAULT_LUT_PATH) == default_lookup()
    assert lut_file.dumps(default_lookup(), DESCRIPTION) == DEFAULT_LUT_PATH.read_text()


def _valid() -> dict:
    return lut_file.to_dict(default_lookup())


def _set(data: dict, path: tuple, value: object) -> dict:
    data = copy.deepcopy(data)
    node = data
    for key in path[:-1]:
        node = node[key]
    if value is _DELETE:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


_DELETE = object()

MALFORMED = [
    ((("schema",), "other"), "schema must be"),
    ((("version",), 2), "version 2 is not supported"),
    ((("extra",), 1), "unknown keys"),
    ((("thumb_roll",), _DELETE), "missing keys"),
    ((("hand_model",), 3), "hand_model must be a string"),
    ((("description",), 3), "description must be a string"),
    ((("fingers", "thumb"), _DELETE), "fingers must have exactly"),
    ((("fingers", "index"), {}), r"fingers\.index must be a list"),
    ((("fingers", "index", 0), [0, 1]), r"fingers\.index\[0\] must be an object"),
    ((("fingers", "index", 1, "pulse"), 1.5), r"fingers\.index\[1\]\.pulse must be an integer"),
    ((("fingers", "index", 1, "pulse"), True), r"fingers\.index\[1\]\.pulse must be an integer"),
    ((("fingers", "ring", 2, "pulse"), 3001), r"fingers\.ring: entry 2 pulse 3001 is outside"),
    ((("fingers", "ring", 2, "pulse"), -1), r"fingers\.ring: entry 2 pulse -1 is outside"),
    ((("fingers", "ring", 2, "pulse"), 0), r"fingers\.ring: duplicate pulses \[0\]"),
    ((("fingers", "pinky", 3, "posture"), [0.0, 1.0]), r"pinky\[3\]\.posture must be a list of 3"),
    ((("fingers", "pinky", 3, "posture", 1), "x"), r"pinky\[3\]\.posture\[1\] must be a number"),
    ((("fingers", "pinky", 3, "posture", 1), math.nan), r"posture\[1\] must be finite"),
    ((("fingers", "pinky", 3, "posture", 2), math.inf), r"posture\[2\] must be finite"),
    ((("fingers", "middle"), [{"pulse": 0, "posture": [0, 0, 0]}]), "at least 2 entries"),
    ((("thumb_yaw", 0, "abduction"), math.nan), r"thumb_yaw\[0\]\.abduction must be finite"),
    ((("thumb_yaw", 0, "pulse"), 1501), r"thumb_yaw: entry 0 pulse 1501 is outside"),
    ((("thumb_roll", 4, "rotation"), None), r"thumb_roll\[4\]\.rotation must be a number"),
    ((("thumb_roll", 4), {"pulse": 1}), r"thumb_roll\[4\] must be an object with keys"),
]


@pytest.mark.parametrize(("edit", "message"), MALFORMED)
def test_every_malformed_file_is_rejected_naming_the_field(
    tmp_path: Path, edit: tuple, message: str
) -> None:
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(_set(_valid(), *edit)))  # json writes NaN/Infinity literals
    with pytest.raises(LutFileError, match=message):
        lut_file.load(path)


def test_unreadable_or_invalid_json(tmp_path: Path) -> None:
    with pytest.raises(LutFileError, match="cannot read"):
        lut_file.load(tmp_path / "missing.json")
    path = tmp_path / "broken.json"
    path.write_text("{not json")
    with pytest.raises(LutFileError, match="not valid JSON"):
        lut_file.load(path)
    path.write_text("[]")
    with pytest.raises(LutFileError, match="top level must be a JSON object"):
        lut_file.load(path)


@pytest.mark.parametrize("entries", [31, 3000], ids=["exhaustive", "k-d tree"])
def test_both_searches_find_the_nearest_entry(entries: int) -> None:
    """Eq. (4)'s k* is the nearest entry whichever search a table's size picks."""
    from mapping.finger_lut import EXHAUSTIVE_MAX

    rng = np.random.default_rng(entries)
    postures = rng.uniform(0.0, 1.5, (entries, 3))
    table = PostureTable.from_entries("index_flex", np.arange(entries), postures)
    assert (entries <= EXHAUSTIVE_MAX) == (entries == 31)
    for x in rng.uniform(-0.2, 1.7, (300, 3)):
        expected = int(np.argmin(np.linalg.norm(postures - x, axis=1)))
        assert table.nearest(x) == expected
