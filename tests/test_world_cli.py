"""The world subcommands as a user runs them."""

import subprocess
import sys

import pytest


def pbi(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "pbi.cli.main", *args], capture_output=True,
                          text=True, cwd=cwd)


@pytest.mark.physics
@pytest.mark.render
def test_random_scene_file_then_render(tmp_path):
    out = pbi("world", "random", "--objects", "5", "--seed", "3", "--out", str(tmp_path / "s.yaml"))
    assert out.returncode == 0, out.stderr
    r = pbi("world", "render", "--scenario", str(tmp_path / "s.yaml"), "--out", str(tmp_path / "r"))
    assert r.returncode == 0, r.stderr
    for name in ("left.png", "right.png", "overview.png"):
        assert (tmp_path / "r" / name).stat().st_size > 10_000


def test_bad_scene_gives_clear_error(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("objects:\n  - {id: a, size: big, colour: blue}\npiles:\n  - {objects: [a]}\n")
    r = pbi("world", "render", "--scenario", str(f), "--out", str(tmp_path / "r"))
    assert r.returncode == 2
    assert "bad.yaml" in r.stderr and "objects[0].colour" in r.stderr and "blue" in r.stderr
    assert "Traceback" not in r.stderr


@pytest.mark.parametrize("n", ["0", "13"])
def test_random_scene_bad_count(tmp_path, n):
    r = pbi("world", "random", "--objects", n, "--seed", "1", "--out", str(tmp_path / "x.yaml"))
    assert r.returncode == 2 and "--objects" in r.stderr


def test_mjcf_prints_model():
    r = pbi("world", "mjcf", "--scenario", "paper_clearance")
    assert r.returncode == 0 and "<mujoco" in r.stdout and "tac_f1_dist_0_0" in r.stdout
