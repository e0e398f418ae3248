"""``pbi learn``, ``pbi rules eval`` and ``pbi rules show``."""

from __future__ import annotations

import json
import math
from pathlib import Path

from pbi.cli.main import main
from pbi.learning.synthetic import DOMAINS, sample_experiences
from pbi.symbols.experience import write_experiences
from pbi.symbols.likelihood import mean_log_likelihood
from pbi.symbols.rules import load_rules

FORMATS = Path(__file__).resolve().parent / "data" / "formats"  # example files of docs/formats.md


def test_learn_eval_show(tmp_path, capsys):
    exps = sample_experiences(DOMAINS["switches"], 150, seed=7)
    write_experiences(exps, tmp_path / "e.jsonl")
    out = tmp_path / "rules.json"
    assert main(["learn", "--experiences", str(tmp_path / "e.jsonl"), "--out", str(out),
                 "--alpha", "0.5", "--p-min", "1e-10", "--seed", "1"]) == 0
    err = capsys.readouterr().err
    assert "rules from 150 experiences" in err
    assert "flip/1" not in err  # stderr is not a terminal here: no progress bar
    rules = load_rules(out)
    assert rules.rules and rules.p_min == 1e-10
    assert main(["rules", "eval", "--rules", str(out), "--experiences",
                 str(tmp_path / "e.jsonl"), "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    figures = json.loads(lines[-1])
    assert figures["n_transitions"] == 150 and figures["n_impossible"] == 0
    assert math.isclose(figures["mean_log_likelihood"], mean_log_likelihood(rules, exps),
                        rel_tol=1e-12)
    assert main(["rules", "show", str(out)]) == 0
    shown = capsys.readouterr().out
    assert "flip(X) :" in shown and "noise" in shown


def test_example_eval(capsys):
    assert main(["rules", "eval", "--rules", str(FORMATS / "rules_blocks.json"),
                 "--experiences", str(FORMATS / "experiences_blocks.jsonl"), "--json"]) == 0
    figures = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    # by hand, as in test_symbols_likelihood: four covered transitions and one by the default
    probs = [0.85 + 0.05e-10, 0.15 + 0.1e-10, 0.1 + 0.05e-10, 1 - 0.1, 0.05e-10]
    expected = sum(math.log(p) for p in probs) / 5
    assert math.isclose(figures["mean_log_likelihood"], expected, rel_tol=1e-12)
    assert figures["n_default"] == 1


def test_bad_input_exits_2_naming_the_place(tmp_path, capsys):
    bad = tmp_path / "r.json"
    bad.write_text('{"format": "pbi-rules/1", "p_min": 1e-10, "default": {"p_noise": 0.1},'
                   ' "rules": [{"action": "a(X)", "context": [], "outcomes": [], "p_noise": 0.5}]}')
    (tmp_path / "e.jsonl").write_text("")
    assert main(["rules", "show", str(bad)]) == 2
    assert f"pbi: error: {bad}: rules[0].outcomes: " in capsys.readouterr().err
    assert main(["learn", "--experiences", str(tmp_path / "e.jsonl"), "--out",
                 str(tmp_path / "o.json")]) == 2
    assert "contains no experiences" in capsys.readouterr().err
    assert main(["learn", "--experiences", str(tmp_path / "e.jsonl"), "--out",
                 str(tmp_path / "o.json"), "--alpha", "-1"]) == 2
    assert "--alpha" in capsys.readouterr().err
    assert not (tmp_path / "o.json").exists()


def test_learn_from_the_first_n(tmp_path, capsys):
    exps = sample_experiences(DOMAINS["switches"], 120, seed=3)
    write_experiences(exps, tmp_path / "e.jsonl")
    write_experiences(exps[:80], tmp_path / "first.jsonl")
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    assert main(["learn", "--experiences", str(tmp_path / "e.jsonl"), "--out", str(a),
                 "--first", "80"]) == 0
    assert "rules from 80 experiences" in capsys.readouterr().err
    assert main(["learn", "--experiences", str(tmp_path / "first.jsonl"), "--out", str(b),
                 "--quiet"]) == 0
    assert a.read_text() == b.read_text()
    for first, message in (("0", "--first: expected an integer ≥ 1"),
                           ("121", "holds 120 experiences, fewer than --first 121")):
        assert main(["learn", "--experiences", str(tmp_path / "e.jsonl"), "--out",
                     str(tmp_path / "c.json"), "--first", first]) == 2
        assert message in capsys.readouterr().err
    assert not (tmp_path / "c.json").exists()
