"""Experience collection: random actions, slightly biased to build towers, on randomised scenes.

Episodes. Episode k of a collection with seed S draws everything from its own generator,
seeded with ``episode_seed(S, k)`` (a :class:`numpy.random.SeedSequence` of (S, k)): the number
of objects (uniform in ``objects_min..objects_max``), the scene
(:func:`pbi.world.scene.random_scene`), the executor's seed and its actions. It runs
``episode_length`` actions and records each transition (s, a, s'). Transition i of the file is
transition i mod L of episode i div L, so the file's content depends on (S, L, the policy and
the executor) only — not on the number of worker processes, nor on interruptions.

Policy (``CollectionPolicy``). With the hand empty (``inhandNil()``) the action is ``grab(x)``
with x uniform over the non-table objects; with an object y in hand it is ``puton(z)`` over the
other objects and the table(s) with weights

    w(z) = 1 + β · height(z)          (height(t) = 0, a block on the table has height 1)

so taller piles are preferred by a factor that grows linearly with their height (β =
``tower_bias``, 0.5 by default: a block on a two-block pile is chosen 2/1.5 ≈ 1.33 times as
often as one on the table, and 2 times as often as the table). With probability
``p_off_policy`` (0.1) the other kind of action is taken instead (grab while holding, puton
with an empty hand: the rules must learn that these change nothing), drawn the same way.

Files. Lines are appended in transition order and flushed (``fsync``) one by one. A sidecar
``<out>.meta.json`` records the settings that determine the content; a later run with the same
``--out`` checks them and resumes: it counts the complete lines already there (a torn last line
from an interruption is cut off), skips the episodes they complete and the transitions of a
partly written episode, and appends the rest. ``n`` may grow between runs.

Workers. With ``workers > 1`` the episodes run in that many processes (``spawn`` context), each
building its own executor (for simulation: its own SimRobot) per episode; transitions stream
back tagged (episode, index) and the parent writes them in order as soon as all earlier ones are
written.
"""

from __future__ import annotations

import json
import logging
import multiprocessing
import os
import queue
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from pbi.agent.executor import Executor
from pbi.errors import InputError, SettingError
from pbi.sim.executor import SceneSymbolicExecutor, SimExecutor
from pbi.symbols.experience import Experience
from pbi.symbols.literal import Atom
from pbi.symbols.rules import load_rules
from pbi.symbols.state import State, write_atomically
from pbi.world.scene import random_scene

log = logging.getLogger(__name__)

META_FORMAT = "pbi-collect/1"


@dataclass(frozen=True)
class CollectionPolicy:
    """The random action policy (see the module docstring)."""

    tower_bias: float = 0.5
    p_off_policy: float = 0.1

    def __post_init__(self) -> None:
        if not (np.isfinite(self.tower_bias) and self.tower_bias >= 0):
            raise SettingError("tower_bias", f"expected a number ≥ 0, got {self.tower_bias}")
        if not 0 <= self.p_off_policy <= 1:
            raise SettingError("p_off_policy", f"expected a probability in [0, 1], got "
                                               f"{self.p_off_policy}")


@dataclass(frozen=True)
class ExecutorSpec:
    """How a worker process builds its executor (picklable for the ``spawn`` context).

    ``kind``: ``"sim"`` (SimRobot + perception + grab/puton), ``"sim-ground-truth"`` (the same
    with the relational state abstracted from the simulator's ground-truth poses — for
    debugging only) or ``"symbolic"`` (successors sampled from the rules file ``rules``).
    """

    kind: str = "sim"
    rules: str | None = None

    KINDS = ("sim", "sim-ground-truth", "symbolic")

    def __post_init__(self) -> None:
        if self.kind not in self.KINDS:
            raise SettingError("kind", f"expected one of {', '.join(self.KINDS)}, "
                                       f"got {self.kind!r}")
        if self.kind == "symbolic" and not self.rules:
            raise SettingError("rules", "the symbolic executor needs a rules file")

    def build(self, seed: int) -> Executor:
        if self.kind == "symbolic":
            assert self.rules is not None
            return SceneSymbolicExecutor(load_rules(self.rules), seed=seed)
        return SimExecutor(seed=seed, ground_truth=self.kind == "sim-ground-truth")

    def describe(self) -> dict:
        out: dict = {"kind": self.kind}
        if self.rules:
            out["rules"] = os.path.abspath(self.rules)
        return out


@dataclass(frozen=True)
class CollectConfig:
    """What determines a collection's content (everything but ``n`` and the worker count)."""

    seed: int = 0
    episode_length: int = 10
    objects_min: int = 3
    objects_max: int = 6
    policy: CollectionPolicy = field(default_factory=CollectionPolicy)
    executor: ExecutorSpec = field(default_factory=ExecutorSpec)

    def __post_init__(self) -> None:
        if self.episode_length < 1:
            raise SettingError("episode_length", f"expected an integer ≥ 1, got "
                                                 f"{self.episode_length}")
        if not 1 <= self.objects_min <= self.objects_max <= 12:
            raise SettingError("objects_min..objects_max", f"expected 1 ≤ min ≤ max ≤ 12, got "
                                                           f"{self.objects_min}..{self.objects_max}")

    def meta(self) -> dict:
        return {"format": META_FORMAT, "seed": self.seed, "episode_length": self.episode_length,
                "objects": [self.objects_min, self.objects_max],
                "policy": asdict(self.policy), "executor": self.executor.describe()}


def episode_seed(seed: int, k: int) -> int:
    """The seed of episode k of a collection with seed ``seed``."""
    return int(np.random.SeedSequence([seed, k]).generate_state(1, np.uint32)[0])


# --------------------------------------------------------------------------- the policy
def _tables(state: State) -> list[str]:
    return sorted(a.args[0] for a in state.facts if a.name == "table" and len(a.args) == 1)


def _held(state: State) -> list[str]:
    return sorted(a.args[0] for a in state.facts if a.name == "inhand" and len(a.args) == 1)


def grab_candidates(state: State) -> list[str]:
    """Objects that grab(x) is drawn from: every non-table object not in hand."""
    tables = set(_tables(state))
    held = set(_held(state))
    return [o for o in state.objects if o not in tables and o not in held]


def puton_weights(state: State, tower_bias: float) -> tuple[list[str], np.ndarray]:
    """Targets of puton(z) and their probabilities ∝ 1 + β·height(z), held objects excluded."""
    held = set(_held(state))
    targets = [o for o in state.objects if o not in held]
    w = np.array([1.0 + tower_bias * (state.value(Atom("height", (o,))) or 0) for o in targets])
    return targets, w / w.sum()


def choose_action(state: State, rng: np.random.Generator, policy: CollectionPolicy) -> Atom:
    """A random action of the collection policy (module docstring)."""
    holding = bool(_held(state))
    puton = holding
    if rng.random() < policy.p_off_policy:
        puton = not puton
    if puton:
        targets, p = puton_weights(state, policy.tower_bias)
        if targets:
            return Atom("puton", (targets[int(rng.choice(len(targets), p=p))],))
    objs = grab_candidates(state)
    if not objs:
        raise InputError("state", "no object to act on")
    return Atom("grab", (objs[int(rng.integers(len(objs)))],))


# --------------------------------------------------------------------------- episodes
def run_episode(executor: Executor, cfg: CollectConfig, k: int) -> Iterator[Experience]:
    """The transitions of episode k, in order (the executor is reset to the episode's scene)."""
    rng = np.random.default_rng(episode_seed(cfg.seed, k))
    n_obj = int(rng.integers(cfg.objects_min, cfg.objects_max + 1))
    scene = random_scene(n_obj, int(rng.integers(2**31)))
    state = executor.reset(scene)
    for _ in range(cfg.episode_length):
        action = choose_action(state, rng, cfg.policy)
        nxt = executor.act(action)
        yield Experience(state, action, nxt)
        state = nxt


def executor_seed(cfg: CollectConfig, k: int) -> int:
    """The seed of episode k's executor (independent of its action stream)."""
    return episode_seed(cfg.seed + 1_000_003, k)


def _line(exp: Experience) -> str:
    return json.dumps(exp.to_json()) + "\n"


# --------------------------------------------------------------------------- the file
def count_complete_lines(path: Path) -> int:
    """Lines of experiences already in ``path``; a torn last line is cut off the file.

    A line that is not a valid experience anywhere but at the end is an error naming it.
    """
    if not path.exists():
        return 0
    data = path.read_bytes()
    good_end = 0
    count = 0
    pos = 0
    lineno = 0
    while pos < len(data):
        nl = data.find(b"\n", pos)
        end = len(data) if nl < 0 else nl + 1
        lineno += 1
        text = data[pos:end]
        ok = nl >= 0
        if ok and text.strip():
            try:
                Experience.from_json(json.loads(text), f"{path}:{lineno}")
            except (json.JSONDecodeError, UnicodeDecodeError, InputError) as exc:
                if end < len(data):
                    raise InputError(f"{path}:{lineno}", f"not a valid experience ({exc}); the "
                                     "file cannot be resumed") from exc
                ok = False
        if not ok:
            break
        if text.strip():
            count += 1
        good_end = end
        pos = end
    if good_end < len(data):
        log.warning("%s: cutting off a torn last line (%d bytes)", path, len(data) - good_end)
        with open(path, "r+b") as f:
            f.truncate(good_end)
    return count


def _check_meta(out: Path, cfg: CollectConfig, existing: int) -> None:
    meta_path = out.with_name(out.name + ".meta.json")
    meta = cfg.meta()
    if meta_path.exists():
        try:
            old = json.loads(meta_path.read_text())
        except json.JSONDecodeError as exc:
            raise InputError(str(meta_path), f"not valid JSON: {exc.msg}") from exc
        if old != meta:
            diff = sorted(k for k in set(old) | set(meta) if old.get(k) != meta.get(k))
            raise InputError(str(out), f"was collected with other settings ({', '.join(diff)} "
                                       f"differ; see {meta_path.name}); resume with the same "
                                       "settings or choose another output file")
    elif existing:
        raise InputError(str(out), f"holds {existing} lines but no {meta_path.name}: not a "
                                   "resumable pbi collect file; choose another output file")
    else:
        write_atomically(meta_path, json.dumps(meta, indent=1) + "\n")


@dataclass(frozen=True)
class Progress:
    done: int  # transitions in the file
    total: int
    written_now: int  # transitions written by this run
    elapsed_s: float


def collect(n: int, out: str | os.PathLike, cfg: CollectConfig, workers: int = 1,
            progress: Callable[[Progress], None] | None = None) -> int:
    """Make ``out`` hold the first ``n`` transitions of the collection ``cfg``; returns how many
    this call wrote (0 when the file was complete already)."""
    if n < 1:
        raise SettingError("n", f"expected an integer ≥ 1, got {n}")
    if workers < 1:
        raise SettingError("workers", f"expected an integer ≥ 1, got {workers}")
    out = Path(out)
    if out.parent and not out.parent.is_dir():
        raise InputError(str(out), f"folder {out.parent} does not exist")
    existing = count_complete_lines(out)
    _check_meta(out, cfg, existing)
    if existing >= n:
        log.info("%s holds %d transitions already (asked for %d)", out, existing, n)
        return 0
    L = cfg.episode_length
    first = existing // L
    last = (n - 1) // L
    t0 = time.perf_counter()
    written = 0
    with open(out, "a") as f:
        def write(i: int, text: str) -> None:
            nonlocal written
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
            written += 1
            if progress:
                progress(Progress(i + 1, n, written, time.perf_counter() - t0))

        lines = _lines_in_process(cfg, first, last) if workers == 1 or first == last \
            else _lines_in_workers(cfg, first, last, workers)
        try:
            for i, text in lines:
                if i < existing:
                    continue
                if i >= n:
                    break
                write(i, text)
        finally:
            close = getattr(lines, "close", None)
            if close:
                close()
    return written


def _lines_in_process(cfg: CollectConfig, first: int, last: int) -> Iterator[tuple[int, str]]:
    L = cfg.episode_length
    for k in range(first, last + 1):
        executor = cfg.executor.build(executor_seed(cfg, k))
        try:
            for j, exp in enumerate(run_episode(executor, cfg, k)):
                yield k * L + j, _line(exp)
        finally:
            executor.close()


def _worker(cfg: CollectConfig, tasks, results) -> None:
    while True:
        k = tasks.get()
        if k is None:
            return
        try:
            executor = cfg.executor.build(executor_seed(cfg, k))
            try:
                for j, exp in enumerate(run_episode(executor, cfg, k)):
                    results.put(("exp", k, j, _line(exp)))
            finally:
                executor.close()
            results.put(("done", k, 0, ""))
        except BaseException:  # reported to the parent, which re-raises
            results.put(("error", k, 0, traceback.format_exc()))
            return


def _lines_in_workers(cfg: CollectConfig, first: int, last: int,
                      workers: int) -> Iterator[tuple[int, str]]:
    ctx = multiprocessing.get_context("spawn")
    tasks = ctx.Queue()
    results = ctx.Queue()
    for k in range(first, last + 1):
        tasks.put(k)
    n_proc = min(workers, last - first + 1)
    for _ in range(n_proc):
        tasks.put(None)
    procs = [ctx.Process(target=_worker, args=(cfg, tasks, results), daemon=True)
             for _ in range(n_proc)]
    for p in procs:
        p.start()
    L = cfg.episode_length
    pending: dict[tuple[int, int], str] = {}
    next_k, next_j = first, 0
    try:
        while next_k <= last:
            key = (next_k, next_j)
            if key in pending:
                yield next_k * L + next_j, pending.pop(key)
                next_j += 1
                if next_j == L:
                    next_k, next_j = next_k + 1, 0
                continue
            try:
                kind, k, j, text = results.get(timeout=5.0)
            except queue.Empty:
                if not any(p.is_alive() for p in procs):
                    raise RuntimeError("all collection workers ended before the collection was "
                                       "complete") from None
                continue
            if kind == "exp":
                pending[(k, j)] = text
            elif kind == "error":
                raise RuntimeError(f"episode {k} failed in a worker:\n{text}")
    finally:
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=10)
