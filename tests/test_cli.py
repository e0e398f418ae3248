import subprocess
import sys

from pbi.cli.main import build_parser, main


def test_help_lists_commands():
    parser = build_parser()
    assert "bench" in parser.format_help()


def test_version_runs():
    out = subprocess.run([sys.executable, "-m", "pbi.cli.main", "--version"],
                         capture_output=True, text=True)
    assert out.returncode == 0 and "pbi" in out.stdout


def test_unknown_command_fails():
    try:
        main(["no-such-command"])
    except SystemExit as exc:
        assert exc.code == 2
    else:
        raise AssertionError("an unknown command must fail")


def test_packaged_files_by_name_or_path(tmp_path, capsys):
    from pbi.data import find_file, packaged_names

    assert packaged_names("rules") == ("blocksworld", "blocksworld_5000", "blocksworld_hand")
    assert packaged_names("scenarios") == ("paper_clearance",)
    by_name = find_file("rules", "blocksworld_hand", "--rules")
    assert by_name == find_file("rules", "blocksworld_hand.json", "--rules")
    assert by_name.is_file() and by_name.parent.parent.name == "data"
    # a path wins over a packaged name, also when it looks like one
    own = tmp_path / "blocksworld_hand.json"
    own.write_text(by_name.read_text())
    assert find_file("rules", str(own), "--rules") == own
    assert main(["rules", "show", "blocksworld_hand"]) == 0
    assert "grab(X)" in capsys.readouterr().out


def test_unknown_packaged_name_lists_the_packaged_ones(capsys):
    assert main(["rules", "show", "blocks"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pbi: error: RULES.json: 'blocks' is neither a file nor the name")
    assert "packaged rule sets: blocksworld, blocksworld_5000, blocksworld_hand" in err
    assert main(["world", "mjcf", "--scenario", "paper"]) == 2
    err = capsys.readouterr().err
    assert "--scenario: 'paper'" in err and "packaged scenarios: paper_clearance" in err


def test_bench_save_writes_figures_with_machine_commit_command_and_date(tmp_path, capsys):
    import argparse
    import datetime
    import json
    import types

    from pbi.cli import bench

    mod = types.SimpleNamespace(run=lambda args: {"steps_per_s": 1234.5, "n": 3})
    out = tmp_path / "results" / "demo.json"
    args = argparse.Namespace(json=True, save=str(out), argv=["bench", "demo", "--save", str(out)])
    assert bench._run("demo", mod, args) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    saved = json.loads(out.read_text())
    assert sorted(p.name for p in out.parent.iterdir()) == ["demo.json"]  # no temporary left
    assert saved["benchmark"] == "demo" and saved["figures"] == {"steps_per_s": 1234.5, "n": 3}
    assert saved["machine"] == printed["machine"] and saved["machine"]["cpu"]
    assert saved["machine"]["cores"] >= 1
    assert saved["command"] == f"pbi bench demo --save {out}"
    assert datetime.datetime.fromisoformat(saved["date"]).tzinfo is not None
    commit = saved["commit"]  # a checkout (the tests run from one) has a commit
    assert commit is None or (len(commit) == 40 and isinstance(saved["uncommitted_changes"], bool))


def test_a_saved_run_counts_changes_to_the_code_not_to_earlier_results(tmp_path):
    from pbi.cli import bench

    git = ["git", "-C", str(tmp_path), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    results = tmp_path / bench.RESULTS_DIR
    results.mkdir(parents=True)
    (results / "world.json").write_text("{}")
    (tmp_path / "code.py").write_text("x = 1\n")
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-qm", "first"], check=True)
    assert bench.git_commit(tmp_path)["dirty"] is False
    (results / "world.json").write_text('{"figures": {}}')  # an earlier run's saved figures
    assert bench.git_commit(tmp_path)["dirty"] is False
    (tmp_path / "code.py").write_text("x = 2\n")
    assert bench.git_commit(tmp_path)["dirty"] is True
    assert bench.git_commit(tmp_path / bench.RESULTS_DIR) is None  # not a checkout's root


def test_bench_times_the_yardstick_just_before_and_just_after_the_benchmark(monkeypatch, capsys):
    import argparse
    import json
    import types

    from pbi.bench import yardstick
    from pbi.cli import bench

    events = []

    def measure():
        events.append("yardstick")
        return yardstick.Yardstick(float(len(events)), 1, 0.0)

    def run(args):
        events.append("benchmark")
        return {"n": 1}

    monkeypatch.setattr(yardstick, "measure", measure)
    args = argparse.Namespace(json=True, save=None, argv=["bench", "demo"])
    assert bench._run("demo", types.SimpleNamespace(run=run), args) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert events == ["yardstick", "benchmark", "yardstick"]
    assert printed["machine"]["yardstick_ms"] == {"before": 1.0, "after": 3.0}
    assert printed["machine"]["cpu"] and printed["n"] == 1


def test_every_benchmark_takes_save_with_its_default_file():
    from pbi.cli import bench

    parser = build_parser()
    for name in bench.BENCHMARKS:
        args = parser.parse_args(["bench", name, "--save"])
        assert args.save == f"benchmarks/results/{name}.json"
        assert parser.parse_args(["bench", name]).save is None
