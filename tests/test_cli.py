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
