"""Experience collection: random actions, slightly biased to build towers, on randomised scenes.

Episodes. Episode k of a collection with seed S draws everything from its own generator,
seeded with ``episode_seed(S, k)`` (a :class:`numpy.random.SeedSequence` of (S, k)): the number
of objects (uniform in ``objects_min..objects_max``), the scene
(:func:`pbi.world.scene.random_scene`), the executor's seed and its actions. It runs
``episode_length`` actions and records each transition (s, a, s'). Transition i of the file is
transition i mod L of episode i div L, so the file's content depends on (S, L, the policy and
the executor) only — not on the number of worker processes, nor on interruptions.

Policy (``CollectionPolicy``): random actions, slightly biased toward towers, that also try
what the paper's learner met. Each step draws, in this order and only for the settings that are
not zero (so a setting at 0 leaves the random stream of a policy without it unchanged):

1. The kind of action. With the hand empty (``inhandNil()``) it is a grab, holding an object a
   puton; with probability ``p_off_policy`` (0.2) it is the other kind (grab with a full hand,
   puton with an empty hand: the rules must learn what these do, usually nothing).
2. grab(x): with probability ``p_grab_covered`` (0.3), and if some object has another on top
   (¬clear(x)), x is uniform over those objects; otherwise x is uniform over the non-table
   objects not in hand.
3. puton(z), z over the objects not in hand and the table(s): with probability
   ``p_hard_support`` (0.4), and if any such support exists, one of these kinds is chosen
   uniformly among those that are not empty, and z uniformly within it:

   - *tall*: height(z) ≥ 2 (z stands on another object);
   - *small or narrow*: size(z) = 1 (the small cylinder, 26 mm radius against 34 mm), or z not
     upright (a lying cylinder offers a narrow ridge);
   - *own pile*: the objects that shared the held object's pile (below or above it) in the state
     in which it was grabbed (the episode remembers it).

   Otherwise z is drawn with weights

       w(z) = 1 + β · height(z)          (height(t) = 0, a block on the table has height 1)

   so taller piles are preferred by a factor that grows linearly with their height (β =
   ``tower_bias``, 0.5 by default: a block on a two-block pile is chosen 2/1.5 ≈ 1.33 times as
   often as one on the table, and 2 times as often as the table).

With the defaults, holding an object: 0.8 puton (0.32 onto a hard support when one exists, 0.48
tower-biased), 0.2 grab (0.06 of a covered object when one exists). A meta file written before
``p_grab_covered`` and ``p_hard_support`` existed is read with both at 0 (the policy of that
time: it resumes with ``--p-off-policy 0.1 --p-grab-covered 0 --p-hard-support 0``).

Files. Lines are appended in transition order and flushed (``fsync``) one by one. A sidecar
``<out>.meta.json`` records the settings that determine the content; a later run with the same
``--out`` checks them and resumes: it counts the complete lines already there (a torn last line
from an interruption is cut off), skips the episodes they complete and the transitions of a
partly written episode, and appends the rest. ``n`` may grow between runs.

Workers. Episodes are jobs of the episode engine (:mod:`pbi.sim.engine`: a local process pool
by default, or Ray): job k builds its own executor (for simulation: its own SimRobot) and
returns episode k's lines, and the engine hands the episodes back in order, so the file is the
same for any worker count and either engine. An interruption loses only the episodes in flight;
a worker that dies loses only its episode, which the engine runs again.
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Callable, Iterator
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import ClassVar

import numpy as np

from pbi.agent.executor import Executor
from pbi.errors import InputError, SettingError
from pbi.sim.engine import EngineSpec, map_indexed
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
    p_off_policy: float = 0.2
    p_grab_covered: float = 0.3
    p_hard_support: float = 0.4

    #: the value of a setting that a meta file written before it existed is read with
    LEGACY: ClassVar[dict[str, float]] = {"p_grab_covered": 0.0, "p_hard_support": 0.0}

    def __post_init__(self) -> None:
        if not (np.isfinite(self.tower_bias) and self.tower_bias >= 0):
            raise SettingError("tower_bias", f"expected a number ≥ 0, got {self.tower_bias}")
        for name in ("p_off_policy", "p_grab_covered", "p_hard_support"):
            p = getattr(self, name)
            if not 0 <= p <= 1:  # also refuses NaN
                raise SettingError(name, f"expected a probability in [0, 1], got {p}")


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


def covered_objects(state: State) -> list[str]:
    """Grab candidates with another object on top (¬clear(x))."""
    clear = state.relations["clear"]
    return [o for o in grab_candidates(state) if (o,) not in clear]


def puton_weights(state: State, tower_bias: float) -> tuple[list[str], np.ndarray]:
    """Targets of puton(z) and their probabilities ∝ 1 + β·height(z), held objects excluded."""
    held = set(_held(state))
    targets = [o for o in state.objects if o not in held]
    w = np.array([1.0 + tower_bias * (state.value(Atom("height", (o,))) or 0) for o in targets])
    return targets, w / w.sum()


def pile_of(state: State, x: str) -> tuple[str, ...]:
    """The objects that share x's pile in ``state`` (below or above x), tables excluded."""
    tables = set(_tables(state))
    above = state.relations["above"]
    return tuple(o for o in state.objects
                 if o != x and o not in tables and ((x, o) in above or (o, x) in above))


def hard_supports(state: State, own_pile: tuple[str, ...] = ()) -> dict[str, list[str]]:
    """The non-empty kinds of hard puton targets (module docstring): ``tall``,
    ``small_or_narrow``, ``own_pile``; held objects and tables excluded."""
    held = set(_held(state))
    tables = set(_tables(state))
    objs = [o for o in state.objects if o not in held and o not in tables]
    upright = state.relations.get("upright", frozenset())
    kinds = {
        "tall": [o for o in objs if (state.value(Atom("height", (o,))) or 0) >= 2],
        "small_or_narrow": [o for o in objs if state.value(Atom("size", (o,))) == 1
                            or (o,) not in upright],
        "own_pile": [o for o in objs if o in own_pile],
    }
    return {k: v for k, v in kinds.items() if v}


def choose_action(state: State, rng: np.random.Generator, policy: CollectionPolicy,
                  own_pile: tuple[str, ...] = ()) -> Atom:
    """A random action of the collection policy (module docstring); ``own_pile`` is the pile
    the held object was grabbed from (:func:`pile_of` in the state before the grab)."""
    holding = bool(_held(state))
    puton = holding
    if rng.random() < policy.p_off_policy:
        puton = not puton
    if puton:
        if policy.p_hard_support > 0 and rng.random() < policy.p_hard_support:
            kinds = hard_supports(state, own_pile if holding else ())
            if kinds:
                group = kinds[sorted(kinds)[int(rng.integers(len(kinds)))]]
                return Atom("puton", (group[int(rng.integers(len(group)))],))
        targets, p = puton_weights(state, policy.tower_bias)
        if targets:
            return Atom("puton", (targets[int(rng.choice(len(targets), p=p))],))
    if policy.p_grab_covered > 0 and rng.random() < policy.p_grab_covered:
        covered = covered_objects(state)
        if covered:
            return Atom("grab", (covered[int(rng.integers(len(covered)))],))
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
    grabbed: tuple[str, tuple[str, ...]] = ("", ())  # the last grab's object and its pile
    for _ in range(cfg.episode_length):
        held = _held(state)
        own = grabbed[1] if held and held[0] == grabbed[0] else ()
        action = choose_action(state, rng, cfg.policy, own)
        if action.name == "grab" and not held:
            grabbed = (action.args[0], pile_of(state, action.args[0]))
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
        if isinstance(old, dict) and isinstance(old.get("policy"), dict):
            old["policy"] = {**CollectionPolicy.LEGACY, **old["policy"]}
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


def episode_lines(cfg: CollectConfig, k: int) -> list[str]:
    """The JSON lines of episode k's transitions (a job for :mod:`pbi.sim.engine`)."""
    executor = cfg.executor.build(executor_seed(cfg, k))
    try:
        return [_line(exp) for exp in run_episode(executor, cfg, k)]
    finally:
        executor.close()


def collect(n: int, out: str | os.PathLike, cfg: CollectConfig, workers: int = 1,
            progress: Callable[[Progress], None] | None = None,
            engine: EngineSpec | None = None) -> int:
    """Make ``out`` hold the first ``n`` transitions of the collection ``cfg``; returns how many
    this call wrote (0 when the file was complete already).

    The episodes run on ``engine`` (default: a process pool of ``workers``; give one or the
    other)."""
    if n < 1:
        raise SettingError("n", f"expected an integer ≥ 1, got {n}")
    if engine is None:
        engine = EngineSpec("pool", workers)
    elif workers != 1:
        raise SettingError("workers", "give the worker count in the engine")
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
    log.info("%s: episodes %d..%d on the %s", out, first, last, engine.describe())
    t0 = time.perf_counter()
    written = 0
    episodes = map_indexed(partial(episode_lines, cfg), range(first, last + 1), engine)
    with open(out, "a") as f:
        try:
            for k, lines in episodes:
                for j, text in enumerate(lines):
                    i = k * L + j
                    if i < existing:
                        continue
                    if i >= n:
                        break
                    f.write(text)
                    f.flush()
                    os.fsync(f.fileno())
                    written += 1
                    if progress:
                        progress(Progress(i + 1, n, written, time.perf_counter() - t0))
        finally:
            close = getattr(episodes, "close", None)
            if close:
                close()
    return written
