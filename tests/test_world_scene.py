"""Scene files: validation with errors that name the field, round trips, random scenes."""

import numpy as np
import pytest

from pbi.errors import InputError
from pbi.robot.workcell import PILE_REACH_M
from pbi.world.scene import (
    PAPER_SCENE,
    load_scene,
    random_scene,
    save_scene,
    scene_from_dict,
)

PAPER = PAPER_SCENE


def base():
    return {
        "objects": [{"id": "a", "size": "big", "colour": "red", "texture_seed": 1},
                    {"id": "b", "size": "small", "colour": "green", "texture_seed": 2}],
        "piles": [{"at": [0.5, 0.0], "objects": ["a", "b"]}],
    }


def test_paper_scene_loads():
    s = load_scene(PAPER)
    assert [o.id for o in s.objects] == ["r1", "r2", "r3", "g1", "g2"]
    sizes = sorted((o.colour, o.size) for o in s.objects)
    assert sizes == [("green", "big"), ("green", "big"), ("red", "big"), ("red", "big"),
                     ("red", "small")]
    assert len(s.piles) == 3
    mixed = [p for p in s.piles if len({s.object(i).colour for i in p.objects}) == 2]
    assert len(mixed) == 2


def test_stacked_heights():
    s = scene_from_dict(base(), "t.yaml")
    poses = s.initial_poses()
    a, b = s.object("a"), s.object("b")
    assert poses["a"].pos[2] == pytest.approx(a.height_m / 2)
    assert poses["b"].pos[2] == pytest.approx(a.height_m + b.height_m / 2)


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d.update(colour_map={}), "colour_map"),
    (lambda d: d["objects"][0].update(weight=3), "objects[0].weight"),
    (lambda d: d["objects"][1].update(colour="blue"), "objects[1].colour"),
    (lambda d: d["piles"].append({"at": [0.5, 0.3], "objects": ["a"]}), "piles[1].objects[0]"),
    (lambda d: d["objects"][0].update(radius_m=0.0), "objects[0].radius_m"),
    (lambda d: d["objects"][0].update(height_m=-0.1), "objects[0].height_m"),
    (lambda d: d["objects"][1].update(id="a"), "objects[1].id"),
    (lambda d: d["objects"][0].update(size="huge"), "objects[0].size"),
    (lambda d: d["piles"][0].update(at=[2.0, 0.0]), "piles[0].at"),
    (lambda d: d["piles"][0]["objects"].append("zz"), "piles[0].objects[2]"),
    (lambda d: d.pop("piles"), "piles"),
])
def test_bad_scene_names_the_field(mutate, field):
    d = base()
    mutate(d)
    with pytest.raises(InputError) as err:
        scene_from_dict(d, "bad.yaml")
    assert "bad.yaml" in str(err.value)
    assert field in str(err.value)


def test_object_in_no_pile():
    d = base()
    d["piles"][0]["objects"] = ["a"]
    with pytest.raises(InputError, match="'b' is in no pile"):
        scene_from_dict(d, "x.yaml")


def test_piles_too_close():
    d = base()
    d["piles"] = [{"at": [0.5, 0.0], "objects": ["a"]}, {"at": [0.52, 0.0], "objects": ["b"]}]
    with pytest.raises(InputError, match="too close"):
        scene_from_dict(d, "x.yaml")


def test_pile_beyond_the_arms_reach():
    """(0.72, 0.3) lies in the table's pile region but 0.78 m from the robot's base axis."""
    d = base()
    d["piles"] = [{"at": [0.72, 0.3], "objects": ["a", "b"]}]
    with pytest.raises(InputError, match=r"piles\[0\].at.*at most 0.64 m from the robot's base"):
        scene_from_dict(d, "x.yaml")


def test_yaml_syntax_error_names_line(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("objects:\n  - {id: a, size: big\npiles: []\n")
    with pytest.raises(InputError, match=r"s.yaml line \d+"):
        load_scene(f)


def test_toml_scene(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('[[objects]]\nid = "a"\nsize = "big"\ncolour = "red"\n\n'
                 '[[piles]]\nat = [0.5, 0.0]\nobjects = ["a"]\n')
    s = load_scene(f)
    assert s.objects[0].id == "a" and s.piles[0].xy == (0.5, 0.0)


def test_missing_file():
    with pytest.raises(InputError, match="not found"):
        load_scene("/nonexistent/scene.yaml")


@pytest.mark.parametrize("seed", range(25))
def test_random_scenes_are_valid_and_round_trip(seed, tmp_path):
    n = 3 + seed % 8
    s = random_scene(n, seed)
    assert len(s.objects) == n
    assert max(len(p.objects) for p in s.piles) <= 3
    assert all(np.hypot(*p.xy) <= PILE_REACH_M for p in s.piles)
    f = tmp_path / "r.yaml"
    save_scene(s, f)
    s2 = load_scene(f)
    assert s2.objects == s.objects and s2.piles == s.piles


def test_random_scene_deterministic():
    assert random_scene(6, 3) == random_scene(6, 3)
    assert random_scene(6, 3) != random_scene(6, 4)
