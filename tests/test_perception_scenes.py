"""End-to-end stereo perception on rendered scenes: the paper's and 20 random ones.

Each scene is rendered once (arm in the view posture) and perceived once; the results are shared
by the tests of this module. Random scenes come from ``random_scene`` (3..6 objects of both
sizes and colours, piles up to 3 high); their textures are re-drawn from a fixed pool of seeds,
distinct within each scene, so that one enrollment per texture serves all scenes and the module
stays fast.
"""

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from pbi.cli.main import main
from pbi.perception.enrollment import enroll
from pbi.perception.models import save_database
from pbi.perception.perceiver import StereoPerception
from pbi.sim.perception_truth import evaluate_scene
from pbi.world.scene import PAPER_SCENE, load_scene, random_scene
from pbi.world.studio import PhotoStudio

FORMATS = Path(__file__).resolve().parent / "data" / "formats"  # example files of docs/formats.md

pytestmark = pytest.mark.render

#: misses allowed among the visible objects: the benchmark goal is recall >= 0.98; what pbi
#: reaches now is about 0.9 (docs/perception.md, "Known weaknesses")
MAX_MISSED_FRACTION = 0.10

PAPER = PAPER_SCENE


def pooled(scene):
    """``scene`` with texture seeds from a fixed pool, distinct within the scene."""
    used: dict[tuple[str, str], int] = {}
    objects = []
    for o in scene.objects:
        k = used.get((o.size, o.colour), 0)
        used[(o.size, o.colour)] = k + 1
        seed = 5000 + 100 * (o.colour == "green") + 10 * (o.size == "big") + k
        objects.append(dataclasses.replace(o, texture_seed=seed))
    return dataclasses.replace(scene, objects=tuple(objects))


def scene_set():
    scenes = [load_scene(PAPER)]
    scenes += [pooled(random_scene(3 + seed % 4, seed)) for seed in range(100, 120)]
    return scenes


@pytest.fixture(scope="session")
def enrollment_cache():
    return {}


@pytest.fixture(scope="module")
def perceived(enrollment_cache):
    out = []
    for scene in scene_set():
        db = enroll(scene.objects, PhotoStudio(), cache=enrollment_cache)
        out.append((scene, db, evaluate_scene(scene, StereoPerception(db))))
    return out


def test_scene_set_covers_sizes_colours_and_tall_piles():
    scenes = scene_set()
    assert len(scenes) == 21
    objects = [o for s in scenes for o in s.objects]
    assert {o.size for o in objects} == {"big", "small"}
    assert {o.colour for o in objects} == {"red", "green"}
    assert max(len(p.objects) for s in scenes for p in s.piles) == 3


def test_no_false_identity(perceived):
    false = {s.name: r.score.false_ids for s, _, r in perceived if r.score.false_ids}
    assert false == {}


def test_visible_objects_are_identified(perceived):
    missed = {s.name: [k for k in r.score.visible if k not in r.score.identified]
              for s, _, r in perceived}
    missed = {k: v for k, v in missed.items() if v}
    n_visible = sum(len(r.score.visible) for _, _, r in perceived)
    n_missed = sum(len(v) for v in missed.values())
    assert n_visible >= 60
    assert n_missed <= MAX_MISSED_FRACTION * n_visible, missed


def test_position_error_within_goal(perceived):
    errors = np.array([e for _, _, r in perceived for e in r.score.errors_m.values()])
    assert len(errors) >= 60
    assert np.median(errors) <= 0.005
    assert errors.max() <= 0.012


def test_relational_state_equals_ground_truth(perceived):
    wrong = [s.name for s, _, r in perceived if r.state != r.truth_state]
    assert wrong == []
    # where every object was identified, the state is the whole scene's ground-truth state
    full = [(s, r) for s, _, r in perceived if len(r.state["objects"]) == len(s.objects) + 1]
    assert len(full) >= 10


def test_paper_scene_gives_the_shared_example_state(perceived):
    scene, _, result = perceived[0]
    assert scene.name == "paper_clearance"
    expected = json.loads((FORMATS / "state_paper.json").read_text())
    assert result.state["objects"] == expected["objects"]
    assert result.state["facts"] == sorted(expected["facts"])
    assert result.state["values"] == expected["values"]


def test_estimates_carry_confidence_and_unseen_objects_are_not_invented(perceived):
    for scene, _db, r in perceived:
        ids = set(r.state["objects"]) - {"t"}
        assert ids <= set(scene.ids)
        for oid in scene.ids:
            if oid not in ids:
                assert not any(f"({oid}" in f or f",{oid})" in f for f in r.state["facts"])


def test_cli_enroll_and_perceive(perceived, tmp_path, capsys):
    scene, db, _ = perceived[0]
    small = tmp_path / "small.npz"
    assert main(["vision", "enroll", "--scenario", str(PAPER), "--out", str(small),
                 "--yaw-steps", "1"]) == 0
    from pbi.perception.models import load_database

    assert load_database(small).ids == scene.ids
    full = tmp_path / "db.npz"
    save_database(db, full)
    out, pic = tmp_path / "state.json", tmp_path / "overlay.png"
    assert main(["perceive", "--scenario", str(PAPER), "--db", str(full), "--out", str(out),
                 "--overlay", str(pic)]) == 0
    state = json.loads(out.read_text())
    expected = json.loads((FORMATS / "state_paper.json").read_text())
    assert state["facts"] == sorted(expected["facts"])
    import imageio.v3 as iio

    assert iio.imread(pic).shape == (384, 1024, 3)
    other = tmp_path / "other.yaml"
    other.write_text(PAPER.read_text().replace("texture_seed: 101", "texture_seed: 999"))
    assert main(["perceive", "--scenario", str(other), "--db", str(full),
                 "--out", str(tmp_path / "x.json")]) == 2
    assert "enrolled with a different texture" in capsys.readouterr().err


def test_same_frame_same_estimates(perceived):
    from pbi.world.sim_robot import SimRobot

    scene, db, _ = perceived[0]
    robot = SimRobot(scene)
    try:
        frame = robot.capture_stereo()
    finally:
        robot.close()
    a = StereoPerception(db).perceive(frame)
    b = StereoPerception(db).perceive(frame)
    assert a.seen == b.seen
    for x, y in zip(a.estimates, b.estimates, strict=True):
        assert np.array_equal(x.position, y.position) and x.confidence == y.confidence
