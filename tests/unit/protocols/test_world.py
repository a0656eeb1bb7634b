"""The world file: the built-in block and random blocks valid and as described, and a bad file
refused with the field named and nothing else touched."""

from __future__ import annotations

import json

import pytest

from protocols.world import CORNERS_MAX, LEAKS_MAX, World, WorldError, block, crowded, load, random_world


def test_the_block_is_lab_scale_with_roofs_of_different_heights_and_a_few_leaks() -> None:
    w = block()
    assert 6 <= len(w.roofs) <= 10 and sum(len(r.leaks) for r in w.roofs) >= 3
    heights = [r.height_m for r in w.roofs]
    assert min(heights) >= 0.2 and max(heights) <= 1.2 and len(set(heights)) == len(heights)
    xs, ys = zip(*(c for r in w.roofs for c in r.corners()), strict=True)
    assert max(xs) - min(xs) <= 10.0 and max(ys) - min(ys) <= 8.0
    assert any(r.polygon is not None for r in w.roofs)  # (an L-shaped one)


@pytest.mark.parametrize("seed", range(5))
def test_a_random_block_is_valid_and_its_roofs_stand_apart(seed: int) -> None:
    w = random_world(seed)
    assert 6 <= len(w.roofs) <= 10
    assert random_world(seed) == w and random_world(seed + 100) != w  # (the seed's, and only its)
    boxes = [r.box for r in w.roofs]
    for i, a in enumerate(boxes):
        for b in boxes[i + 1:]:
            assert a is not None and b is not None
            assert a[2] <= b[0] or b[2] <= a[0] or a[3] <= b[1] or b[3] <= a[1], (a, b)


def test_a_world_file_loads_and_a_bad_one_is_refused_naming_the_field(tmp_path) -> None:
    good = tmp_path / "world.json"
    good.write_text(json.dumps(block().model_dump(mode="json")))
    assert load(str(good)) == block()
    assert load("block") == block() and load("random:3") == random_world(3)
    cases = {
        "not json": ("{roofs:", "not a JSON world file"),
        "a roof with both shapes": ({"roofs": [{"box": [0, 0, 1, 1], "polygon": [[0, 0], [1, 0], [1, 1]],
                                                "height_m": 0.5, "temp_c": 10}]}, "roofs.0: Value error, a roof is"),
        "too high": ({"roofs": [{"box": [0, 0, 1, 1], "height_m": 5.0, "temp_c": 10}]}, "roofs.0.height_m"),
        "a leak off its roof": ({"roofs": [{"box": [0, 0, 1, 1], "height_m": 0.5, "temp_c": 10,
                                            "leaks": [{"x": 3, "y": 3, "size_m": 0.2, "temp_c": 25}]}]},
                                "leak 1 at (3.0, 3.0) is not on the roof"),
        "outside the walls": ({"roofs": [{"box": [0, 0, 9, 1], "height_m": 0.5, "temp_c": 10}]}, "outside the walls"),
        "a misspelt field": ({"ground_C": 5}, "ground_C: Extra inputs"),
        "nested past the decoder": ('{"roofs": ' + "[" * 100_000 + "]" * 100_000 + "}", "nested too deeply"),
    }
    for what, (content, words) in cases.items():
        bad = tmp_path / "bad.json"
        bad.write_text(content if isinstance(content, str) else json.dumps(content))
        with pytest.raises(WorldError) as err:
            load(str(bad))
        assert str(err.value).startswith(f"{bad}: ") and words in str(err.value), (what, str(err.value))
        assert bad.read_text() == (content if isinstance(content, str) else json.dumps(content))  # (untouched)
    with pytest.raises(WorldError, match="cannot read it"):
        load(str(tmp_path / "missing.json"))
    with pytest.raises(WorldError, match="whole number"):
        load("random:x")
    assert isinstance(World.model_validate({}), World)  # (an empty room is a world)


def test_a_world_at_every_limit_loads_and_one_leak_or_corner_more_is_refused(tmp_path) -> None:
    """The limits that keep the emulated camera inside the vehicle's tick (`bench world` times
    them): the crowded world holds as many leaks and corners as a world may, and loads from its file."""
    world = crowded().model_dump(mode="json")
    assert sum(len(r["leaks"]) for r in world["roofs"]) == LEAKS_MAX and len(world["roofs"]) == 200
    assert sum(len(r["polygon"]) for r in world["roofs"]) == CORNERS_MAX
    path = tmp_path / "crowded.json"
    path.write_text(json.dumps(world))
    assert load(str(path)) == crowded()
    leaky = json.loads(json.dumps(world))
    roof = leaky["roofs"][0]
    roof["leaks"].append(dict(roof["leaks"][0]))
    cornered = json.loads(json.dumps(world))
    cornered["roofs"][0]["polygon"].insert(1, cornered["roofs"][0]["polygon"][0])
    for content, words in ((leaky, f"{LEAKS_MAX + 1} leaks in all: a world holds at most {LEAKS_MAX}"),
                           (cornered, f"{CORNERS_MAX + 1} roof corners in all")):
        path.write_text(json.dumps(content))
        with pytest.raises(WorldError, match=words):
            load(str(path))
