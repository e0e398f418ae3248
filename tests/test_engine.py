"""The episode engine: order by index, a dead worker's job rerun, errors; collection on it.

The process pool is tested in full here. The Ray engine's tests run where the ``ray`` extra is
installed (a local Ray started by the test, nothing else); elsewhere they are skipped.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from dataclasses import dataclass
from functools import partial
from pathlib import Path

import engine_jobs
import pytest
from engine_jobs import die_on_one, fail_on_three, record_and_stall, square_late

from pbi.cli import flags
from pbi.cli.main import main
from pbi.data import packaged_path
from pbi.errors import SettingError
from pbi.sim.collect import CollectConfig, ExecutorSpec, collect, executor_seed
from pbi.sim.engine import EngineSpec, JobError, WorkerLost, map_indexed


class Killer(threading.Thread):
    """Kills the process whose pid appears in ``folder/stall.pid`` (a worker mid-job)."""

    def __init__(self, folder: Path):
        super().__init__(daemon=True)
        self.folder = folder
        self.killed: int | None = None

    def run(self) -> None:
        pid_file = self.folder / "stall.pid"
        deadline = time.monotonic() + 300
        while not pid_file.exists() and time.monotonic() < deadline:
            time.sleep(0.05)
        if pid_file.exists():
            pid = int(pid_file.read_text())
            assert pid != os.getpid()
            os.kill(pid, signal.SIGKILL)
            self.killed = pid


def attempts(folder: Path) -> dict[int, int]:
    out: dict[int, int] = {}
    for f in folder.glob("attempt_*"):
        i = int(f.name.split("_")[1])
        out[i] = out.get(i, 0) + 1
    return out


# --------------------------------------------------------------------------- pool
def test_results_come_in_index_order_for_any_worker_count():
    indices = [4, 0, 7, 2, 9, 1]
    expected = [(i, square_late(i)) for i in indices]
    for workers in (1, 2, 3):
        got = list(map_indexed(square_late, indices, EngineSpec("pool", workers)))
        assert got == expected, workers


def test_an_error_in_a_job_names_its_index():
    for workers in (1, 2):
        with pytest.raises((JobError, ValueError), match="three is bad") as info:
            list(map_indexed(fail_on_three, range(6), EngineSpec("pool", workers)))
        if workers > 1:
            assert info.value.index == 3 and "ValueError" in str(info.value)


def killed_job_runs_again(folder: Path, engine: EngineSpec, n: int) -> None:
    """Map n jobs on ``engine`` while job 2's worker is killed mid-job: every result arrives in
    order, and only job 2 ran twice, the first time in the killed process."""
    killer = Killer(folder)
    killer.start()
    got = list(map_indexed(partial(record_and_stall, str(folder), 2), range(n), engine))
    killer.join(timeout=5)
    assert killer.killed is not None
    assert got == [(i, 10 * i) for i in range(n)]
    assert attempts(folder) == {i: 1 + (i == 2) for i in range(n)}
    assert (folder / f"attempt_2_{killer.killed}").exists()


def test_a_killed_worker_loses_only_its_job_which_runs_again(tmp_path):
    killed_job_runs_again(tmp_path, EngineSpec("pool", 2), 6)


def test_a_job_whose_worker_always_dies_is_given_up():
    with pytest.raises(WorkerLost, match="job 1: its worker died 2 times"):
        list(map_indexed(die_on_one, range(3), EngineSpec("pool", 2, max_retries=1)))


def test_engine_settings_are_checked():
    with pytest.raises(SettingError, match="workers"):
        EngineSpec("pool", 0)
    with pytest.raises(SettingError, match="engine"):
        EngineSpec("dask")
    with pytest.raises(SettingError, match="ray_address"):
        EngineSpec("pool", 2, address="head:6379")
    with pytest.raises(SettingError, match="indices"):
        map_indexed(square_late, [1, 1])


# --------------------------------------------------------------------------- collection
@pytest.fixture()
def world_rules():
    # the rules shipped with pbi: the symbolic executor samples successors from them
    return str(packaged_path("rules", "blocksworld.json"))


class StallOnce:
    """An executor that, on the first try of one episode, stalls at its third action until
    killed (it announces its pid in ``folder/stall.pid``)."""

    def __init__(self, inner, folder: Path, stall: bool):
        self.inner, self.folder, self.stall, self.acts = inner, folder, stall, 0

    def reset(self, scene):
        return self.inner.reset(scene)

    def act(self, action):
        self.acts += 1
        if self.stall and self.acts == 3 and not (self.folder / "stall.pid").exists():
            record_and_stall(str(self.folder), 0, 0)
        return self.inner.act(action)

    def close(self):
        self.inner.close()


@dataclass(frozen=True)
class StallingSpec(ExecutorSpec):
    folder: str = ""
    stall_seed: int = -1

    def build(self, seed: int):
        return StallOnce(super().build(seed), Path(self.folder), seed == self.stall_seed)


def _cfg(world_rules, spec=None, seed=5) -> CollectConfig:
    return CollectConfig(seed=seed, episode_length=4,
                         executor=spec or ExecutorSpec("symbolic", world_rules))


def test_collection_with_a_killed_worker_gives_the_same_file(tmp_path, world_rules):
    ref = tmp_path / "ref.jsonl"
    collect(24, ref, _cfg(world_rules))
    stall_dir = tmp_path / "stall"
    stall_dir.mkdir()
    spec = StallingSpec("symbolic", world_rules, str(stall_dir),
                        executor_seed(_cfg(world_rules), 3))
    killer = Killer(stall_dir)
    killer.start()
    out = tmp_path / "killed.jsonl"
    assert collect(24, out, _cfg(world_rules, spec), engine=EngineSpec("pool", 2)) == 24
    killer.join(timeout=5)
    assert killer.killed is not None
    assert out.read_bytes() == ref.read_bytes()


def test_collect_refuses_workers_beside_an_engine(tmp_path, world_rules):
    with pytest.raises(SettingError, match="workers"):
        collect(4, tmp_path / "e.jsonl", _cfg(world_rules), workers=2,
                engine=EngineSpec("pool", 2))


def test_cli_ray_flags_without_ray_give_a_clear_error(tmp_path, capsys, world_rules,
                                                      monkeypatch):
    monkeypatch.setattr(flags, "ray_installed", lambda: False)  # as if ray were missing
    for argv, name in ((["--ray"], "--ray"), (["--ray-address", "auto"], "--ray-address")):
        code = main(["collect", "--n", "3", "--out", str(tmp_path / "e.jsonl"), "--executor",
                     "symbolic", "--world-rules", world_rules, *argv])
        assert code == 2
        assert f"{name}: needs the optional dependency ray" in capsys.readouterr().err
    assert not (tmp_path / "e.jsonl").exists()


def test_cli_engine_flags_are_checked(tmp_path, capsys, world_rules):
    base = ["collect", "--n", "3", "--out", str(tmp_path / "e.jsonl"), "--executor",
            "symbolic", "--world-rules", world_rules]
    assert main([*base, "--workers", "0"]) == 2
    assert "--workers: expected an integer ≥ 1" in capsys.readouterr().err
    assert main([*base, "--ray-address", " "]) == 2
    assert "--ray-address: expected a Ray address" in capsys.readouterr().err


# --------------------------------------------------------------------------- Ray
@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray", reason="the ray extra is not installed")
    # the test functions travel by value: Ray's workers do not import the tests folder
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    ray.cloudpickle.register_pickle_by_value(engine_jobs)
    ray.init(address="local", num_cpus=2, include_dashboard=False, log_to_driver=False,
             configure_logging=False)
    yield ray
    ray.shutdown()


def test_ray_gives_the_pool_file_for_one_and_two_tasks(tmp_path, world_rules, local_ray):
    pool = tmp_path / "pool.jsonl"
    collect(24, pool, _cfg(world_rules), engine=EngineSpec("pool", 2))
    for workers in (1, 2):
        out = tmp_path / f"ray{workers}.jsonl"
        assert collect(24, out, _cfg(world_rules), engine=EngineSpec("ray", workers)) == 24
        assert out.read_bytes() == pool.read_bytes()
    got = list(map_indexed(square_late, [3, 1, 2], EngineSpec("ray", 2)))
    assert got == [(i, square_late(i)) for i in (3, 1, 2)]


def test_ray_reruns_a_task_whose_worker_was_killed(tmp_path, local_ray):
    killed_job_runs_again(tmp_path, EngineSpec("ray", 2), 5)


def test_ray_names_a_failed_task(local_ray):
    with pytest.raises(JobError, match="three is bad") as info:
        list(map_indexed(fail_on_three, range(5), EngineSpec("ray", 2)))
    assert info.value.index == 3
