"""The vision database file: round trip, atomic write, errors naming the file and field."""

import numpy as np
import pytest

from pbi.errors import InputError
from pbi.perception.models import ModelDatabase, load_database, save_database
from pbi.robot.objects import ObjectSpec

SPECS = (ObjectSpec("a", "big", "red", 1, 0.034, 0.1), ObjectSpec("b", "small", "green", 2,
                                                                   0.026, 0.075))


def db():
    rng = np.random.default_rng(0)
    d = rng.random((5, 128)).astype(np.float32)
    return ModelDatabase(SPECS, d, np.array([0, 0, 1, 1, 1]), rng.random((5, 3)),
                         np.arange(5), {"yaw_steps": 12})


def test_round_trip(tmp_path):
    path = tmp_path / "db.npz"
    save_database(db(), path)
    back = load_database(path)
    assert back.objects == SPECS
    assert np.array_equal(back.desc, db().desc) and np.array_equal(back.owner, db().owner)
    assert np.allclose(back.points, db().points)
    assert back.settings == {"yaw_steps": 12}
    assert back.counts() == {"a": 2, "b": 3}
    assert [p.name for p in tmp_path.iterdir()] == ["db.npz"]  # no temporary left


def test_missing_and_foreign_files(tmp_path):
    with pytest.raises(InputError, match="not found"):
        load_database(tmp_path / "none.npz")
    bad = tmp_path / "x.npz"
    bad.write_text("hello")
    with pytest.raises(InputError, match="x.npz"):
        load_database(bad)
    np.savez(tmp_path / "y.npz", desc=np.zeros((1, 128)))
    with pytest.raises(InputError, match=r"y.npz: format.*missing"):
        load_database(tmp_path / "y.npz")


def test_bad_shapes_name_the_field(tmp_path):
    d = db()
    path = tmp_path / "db.npz"
    save_database(ModelDatabase(d.objects, d.desc, d.owner, d.points[:, :2], d.view, {}), path)
    with pytest.raises(InputError, match=r"points.*\(5, 3\)"):
        load_database(path)
    save_database(ModelDatabase(d.objects, d.desc, d.owner + 5, d.points, d.view, {}), path)
    with pytest.raises(InputError, match="owner"):
        load_database(path)


def test_check_covers():
    d = db()
    d.check_covers(SPECS[:1], "scene.yaml")
    with pytest.raises(InputError, match="'c' is not in the vision database"):
        d.check_covers((ObjectSpec("c", "big", "red", 3, 0.034, 0.1),), "scene.yaml")
    with pytest.raises(InputError, match="different texture"):
        d.check_covers((ObjectSpec("a", "big", "red", 99, 0.034, 0.1),), "scene.yaml")


def test_check_covers_refuses_a_changed_texture():
    from pbi.perception.models import texture_digest

    d = db()
    good = ModelDatabase(d.objects, d.desc, d.owner, d.points, d.view,
                         {"texture_sha1": {"a": texture_digest(SPECS[0])}})
    good.check_covers(SPECS[:1], "scene.yaml")
    stale = ModelDatabase(d.objects, d.desc, d.owner, d.points, d.view,
                          {"texture_sha1": {"a": "0" * 40}})
    with pytest.raises(InputError, match="different texture"):
        stale.check_covers(SPECS[:1], "scene.yaml")
