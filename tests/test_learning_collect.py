"""Experience collection with the symbolic executor: resuming, determinism, the policy, errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pbi.cli.main import main
from pbi.errors import InputError, SettingError
from pbi.sim.collect import (
    CollectConfig,
    CollectionPolicy,
    ExecutorSpec,
    choose_action,
    collect,
    count_complete_lines,
    covered_objects,
    episode_seed,
    hard_supports,
    pile_of,
    puton_weights,
)
from pbi.symbols.experience import read_experiences
from pbi.symbols.literal import Atom, Literal
from pbi.symbols.state import State

FORMATS = Path(__file__).resolve().parent / "data" / "formats"  # example files of docs/formats.md


@pytest.fixture()
def world_rules():
    return str(FORMATS / "rules_blocks.json")


def _cfg(world_rules, **kw) -> CollectConfig:
    return CollectConfig(seed=kw.pop("seed", 3), episode_length=kw.pop("episode_length", 5),
                         executor=ExecutorSpec("symbolic", world_rules), **kw)


def test_resume_after_interruption_gives_the_uninterrupted_file(tmp_path, world_rules):
    cfg = _cfg(world_rules)
    full = tmp_path / "full.jsonl"
    assert collect(40, full, cfg) == 40

    part = tmp_path / "part.jsonl"

    def interrupt(p):
        if p.done == 13:  # in the middle of episode 2 (5 transitions an episode)
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        collect(40, part, cfg, progress=interrupt)
    assert count_complete_lines(part) == 13
    with open(part, "a") as f:  # a line torn by the interruption
        f.write('{"state": {"objects": ["t", "r1"], "fac')
    assert collect(23, part, cfg) == 10  # resumes, stops in the middle of an episode
    assert collect(40, part, cfg, workers=2) == 17  # and grows the file in another run
    assert part.read_bytes() == full.read_bytes()
    assert collect(40, part, cfg) == 0  # complete: nothing to do


def test_same_file_for_any_worker_count(tmp_path, world_rules):
    cfg = _cfg(world_rules, seed=11, episode_length=4)
    one, two = tmp_path / "one.jsonl", tmp_path / "two.jsonl"
    collect(30, one, cfg, workers=1)
    collect(30, two, cfg, workers=2)
    assert one.read_bytes() == two.read_bytes()
    exps = list(read_experiences(one))
    assert len(exps) == 30
    # consecutive transitions of an episode chain: s'_i = s_{i+1}
    for i in range(29):
        if (i + 1) % 4:
            assert exps[i].next == exps[i + 1].state
    other = tmp_path / "other.jsonl"
    collect(30, other, _cfg(world_rules, seed=12, episode_length=4))
    assert other.read_bytes() != one.read_bytes()


def test_episode_seeds_differ_and_are_stable():
    seeds = {episode_seed(0, k) for k in range(100)}
    assert len(seeds) == 100
    assert episode_seed(5, 7) == episode_seed(5, 7)
    assert episode_seed(5, 7) != episode_seed(7, 5)


def _holding_state() -> State:
    # a on t, b on a, c in hand: heights t 0, a 1, b 2
    facts = {Atom("table", ("t",)), Atom("on", ("a", "t")), Atom("on", ("b", "a")),
             Atom("inhand", ("c",))} | {Atom("block", (x,)) for x in "abc"}
    return State(("t", "a", "b", "c"), frozenset(facts), {})


def test_puton_weights_prefer_taller_piles():
    targets, p = puton_weights(_holding_state(), 0.5)
    assert targets == ["t", "a", "b"]
    np.testing.assert_allclose(p, np.array([1.0, 1.5, 2.0]) / 4.5)
    _, flat = puton_weights(_holding_state(), 0.0)
    np.testing.assert_allclose(flat, [1 / 3] * 3)


def action_counts(state: State, policy: CollectionPolicy, n: int, seed: int,
                  own_pile: tuple[str, ...] = ()) -> dict[str, int]:
    """How often each action is drawn in n draws of the policy in ``state``."""
    rng = np.random.default_rng(seed)
    counts: dict[str, int] = {}
    for _ in range(n):
        a = str(choose_action(state, rng, policy, own_pile))
        counts[a] = counts.get(a, 0) + 1
    return counts


def assert_frequencies(counts: dict[str, int], expected: dict[str, float], n: int) -> None:
    """Each action's frequency within 4 standard deviations of its probability."""
    assert set(counts) == set(expected)
    for a, p in expected.items():
        sigma = np.sqrt(p * (1 - p) / n)
        assert abs(counts[a] / n - p) < 4 * sigma, a


def test_policy_frequencies_match_the_documented_bias():
    policy = CollectionPolicy(tower_bias=0.5, p_off_policy=0.1, p_grab_covered=0.0,
                              p_hard_support=0.0)
    n = 9000
    counts = action_counts(_holding_state(), policy, n, seed=0)
    # holding c: puton with 0.9 split 1 : 1.5 : 2; grab (off policy) 0.1 uniform over a, b
    expected = {"puton(t)": 0.9 / 4.5, "puton(a)": 0.9 * 1.5 / 4.5, "puton(b)": 0.9 * 2 / 4.5,
                "grab(a)": 0.05, "grab(b)": 0.05}
    assert_frequencies(counts, expected, n)


def test_bias_raises_the_height_of_puton_targets(tmp_path, world_rules):
    def mean_target_height(beta: float) -> float:
        out = tmp_path / f"b{beta}.jsonl"
        collect(300, out, _cfg(world_rules, seed=1, episode_length=10,
                               policy=CollectionPolicy(tower_bias=beta, p_off_policy=0.0,
                                                       p_hard_support=0.0)))
        hs = [e.state.value(Atom("height", e.action.args)) for e in read_experiences(out)
              if e.action.name == "puton"]
        assert len(hs) > 50
        return float(np.mean(hs))

    assert mean_target_height(3.0) > mean_target_height(0.0) + 0.2


def test_resume_with_other_settings_is_refused(tmp_path, world_rules):
    out = tmp_path / "e.jsonl"
    collect(5, out, _cfg(world_rules, seed=1))
    with pytest.raises(InputError, match="seed"):
        collect(10, out, _cfg(world_rules, seed=2))
    foreign = tmp_path / "foreign.jsonl"
    foreign.write_text(out.read_text())
    with pytest.raises(InputError, match="not a resumable"):
        collect(10, foreign, _cfg(world_rules, seed=1))


def test_a_broken_line_inside_the_file_is_an_error_naming_it(tmp_path, world_rules):
    out = tmp_path / "e.jsonl"
    collect(6, out, _cfg(world_rules))
    lines = out.read_text().splitlines(keepends=True)
    lines[2] = '{"state": 1}\n'
    out.write_text("".join(lines))
    with pytest.raises(InputError, match=r"e\.jsonl:3"):
        collect(10, out, _cfg(world_rules))


@pytest.mark.parametrize("argv, message", [
    (["--n", "0"], "--n: expected an integer ≥ 1"),
    (["--n", "5", "--workers", "0"], "--workers: expected an integer ≥ 1"),
    (["--n", "5", "--objects", "3-x"], "--objects: expected N or MIN-MAX"),
    (["--n", "5", "--objects", "5-2"], "--objects: expected 1 ≤ min ≤ max ≤ 12"),
    (["--n", "5", "--tower-bias", "-1"], "--tower-bias: expected a number ≥ 0"),
    (["--n", "5", "--p-off-policy", "2"], "--p-off-policy: expected a probability"),
    (["--n", "5", "--episode-length", "0"], "--episode-length: expected an integer ≥ 1"),
])
def test_bad_arguments_give_clear_errors(tmp_path, capsys, world_rules, argv, message):
    out = tmp_path / "e.jsonl"
    code = main(["collect", "--out", str(out), "--executor", "symbolic", "--world-rules",
                 world_rules, *argv])
    assert code == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_symbolic_executor_needs_rules(tmp_path, capsys):
    code = main(["collect", "--n", "3", "--out", str(tmp_path / "e.jsonl"), "--executor",
                 "symbolic"])
    assert code == 2
    assert "--world-rules: the symbolic executor needs a rules file" in capsys.readouterr().err
    code = main(["collect", "--n", "3", "--out", str(tmp_path / "e.jsonl"), "--executor",
                 "symbolic", "--world-rules", str(tmp_path / "missing.json")])
    assert code == 2
    assert "missing.json" in capsys.readouterr().err


def test_cli_writes_valid_experiences(tmp_path, capsys, world_rules):
    out = tmp_path / "e.jsonl"
    assert main(["collect", "--n", "12", "--out", str(out), "--executor", "symbolic",
                 "--world-rules", world_rules, "--seed", "4"]) == 0
    err = capsys.readouterr().err
    assert "collect: wrote 12 transitions" in err
    assert "12/12" not in err  # stderr is not a terminal here: no progress bar
    exps = list(read_experiences(out))
    assert len(exps) == 12
    assert all(e.action.name in ("grab", "puton") for e in exps)
    meta = json.loads((tmp_path / "e.jsonl.meta.json").read_text())
    assert meta["seed"] == 4 and meta["executor"]["kind"] == "symbolic"


def _pile_state(holding: bool) -> State:
    # s (small) on a on t, b lying on t; c in hand when holding (grabbed from a's pile)
    facts = {Atom("table", ("t",)), Atom("on", ("a", "t")), Atom("on", ("s", "a")),
             Atom("on", ("b", "t"))} | {Atom("block", (x,)) for x in "absc"} \
        | {Atom("upright", (x,)) for x in "asc"}
    if holding:
        facts.add(Atom("inhand", ("c",)))
    else:
        facts.add(Atom("on", ("c", "b")))
    sizes = {Atom("size", (x,)): 1 if x == "s" else 2 for x in "absc"}
    return State(("t", "a", "b", "s", "c"), frozenset(facts), sizes)


def test_hard_supports_and_covered_objects():
    held = _pile_state(holding=True)
    assert hard_supports(held, ("b",)) == {"tall": ["s"], "small_or_narrow": ["b", "s"],
                                           "own_pile": ["b"]}
    assert "own_pile" not in hard_supports(held)
    empty = _pile_state(holding=False)
    assert covered_objects(empty) == ["a", "b"]
    assert pile_of(empty, "c") == ("b",) and pile_of(empty, "a") == ("s",)


def test_policy_frequencies_with_hard_supports_and_covered_grabs():
    policy = CollectionPolicy(tower_bias=0.5, p_off_policy=0.2, p_grab_covered=0.3,
                              p_hard_support=0.4)
    n = 12000
    counts = action_counts(_pile_state(holding=True), policy, n, seed=1, own_pile=("b",))
    # holding c: heights t 0, a 1, b 1, s 2; the tower-biased weights 1 : 1.5 : 1.5 : 2 (t a b s)
    tower = dict(zip("tabs", np.array([1.0, 1.5, 1.5, 2.0]) / 6.0, strict=True))
    hard = {"s": 1 / 3 + 1 / 6, "b": 1 / 6 + 1 / 3}  # tall {s}, small/narrow {b, s}, own {b}
    expected = {f"puton({z})": 0.8 * (0.6 * tower[z] + 0.4 * hard.get(z, 0.0)) for z in "tabs"}
    # off policy (0.2): a covered object (a, the only one) with 0.3, else uniform over a, b, s
    expected.update({f"grab({x})": 0.2 * (0.3 * (x == "a") + 0.7 / 3) for x in "abs"})
    assert_frequencies(counts, expected, n)


def test_episodes_try_more_hard_cases_than_the_old_policy(tmp_path, world_rules):
    def counts(policy: CollectionPolicy) -> tuple[int, int, int]:
        out = tmp_path / f"{policy.p_hard_support}.jsonl"
        collect(300, out, _cfg(world_rules, seed=2, episode_length=10, policy=policy))
        exps = list(read_experiences(out))
        covered = sum(e.action.name == "grab"
                      and not e.state.holds(Literal(Atom("clear", e.action.args))) for e in exps)
        onto_small = sum(e.action.name == "puton"
                         and e.state.value(Atom("size", e.action.args)) == 1 for e in exps)
        # grab with a full hand, puton with an empty one
        off = sum((e.action.name == "grab") != e.state.holds(Literal(Atom("inhandNil", ())))
                  for e in exps)
        return covered, onto_small, off

    new = counts(CollectionPolicy())
    old = counts(CollectionPolicy(p_off_policy=0.1, p_grab_covered=0.0, p_hard_support=0.0))
    assert all(n > o for n, o in zip(new, old, strict=True)), (new, old)


def test_an_old_meta_file_resumes_with_the_new_settings_at_zero(tmp_path, world_rules):
    old = CollectionPolicy(p_off_policy=0.1, p_grab_covered=0.0, p_hard_support=0.0)
    out = tmp_path / "e.jsonl"
    collect(5, out, _cfg(world_rules, policy=old))
    meta_path = tmp_path / "e.jsonl.meta.json"
    meta = json.loads(meta_path.read_text())
    meta["policy"] = {"tower_bias": 0.5, "p_off_policy": 0.1}  # as written before them
    meta_path.write_text(json.dumps(meta))
    assert collect(10, out, _cfg(world_rules, policy=old)) == 5
    with pytest.raises(InputError, match="policy"):
        collect(15, out, _cfg(world_rules))


@pytest.mark.parametrize("field, flag", [("p_grab_covered", "--p-grab-covered"),
                                         ("p_hard_support", "--p-hard-support")])
def test_policy_probabilities_are_checked(tmp_path, capsys, world_rules, field, flag):
    with pytest.raises(SettingError, match=field):
        CollectionPolicy(**{field: 1.5})
    with pytest.raises(SettingError, match=field):
        CollectionPolicy(**{field: float("nan")})
    code = main(["collect", "--n", "3", "--out", str(tmp_path / "e.jsonl"), "--executor",
                 "symbolic", "--world-rules", world_rules, flag, "-0.1"])
    assert code == 2
    assert f"{flag}: expected a probability in [0, 1], got -0.1 (setting {field})" \
        in capsys.readouterr().err
