"""The run report in a real browser: headless Chromium (Debian's ``chromium``, installed by
``make test``), driven through its DevTools protocol by playwright-core (web/node_modules).

The run is ``tests/data/report_run``, a real two-action run of the simulated robot made with

    pbi agent --scenario tests/data/report_scene.yaml --goal GOAL.json \\
        --rules rules/blocksworld.json --out tests/data/report_run --max-steps 3

(GOAL.json: ``{"builtin": "clearance"}``; report.html and report/ deleted afterwards; the rule
set has since moved into the package, ``--rules blocksworld``, and the page finds it by its
name). The test rebuilds its page from those files alone in a copy of the folder and loads it
from disk.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

from pbi.report.page import build_report, web_modules

REPO = Path(__file__).resolve().parents[1]
RUN = REPO / "tests" / "data" / "report_run"
CHECK = REPO / "tests" / "browser" / "check_report.cjs"
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")


@pytest.mark.render
def test_report_renders_in_chromium(tmp_path):
    if not Path(CHROMIUM).exists():
        pytest.skip(f"no Chromium at {CHROMIUM} (make test installs Debian's chromium)")
    modules = web_modules()
    if not (modules / "playwright-core").is_dir() or shutil.which("node") is None:
        pytest.skip("playwright-core or node missing (make setup runs npm ci in web/)")
    run = tmp_path / "run"
    shutil.copytree(RUN, run)
    build_report(run)
    res = subprocess.run(["node", str(CHECK), str(modules), str(run / "report.html")],
                         capture_output=True, text=True, timeout=120,
                         env={**os.environ, "CHROMIUM": CHROMIUM})
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout.strip().splitlines()[-1])
    assert out["console_errors"] == [] and out["page_errors"] == []
    assert out["network"] == []  # everything from the run folder or inline
    steps = [json.loads(x) for x in (run / "steps.jsonl").read_text().splitlines()]
    n = sum(isinstance(s["step"], int) for s in steps)
    assert out["timeline_steps"] == n == out["details"] == 2
    assert out["figures"] >= 2 * 4 and out["broken_images"] == []
    assert out["replay"] == "drawn"
    canvas = out["canvas"]
    assert canvas["width"] > 100 and canvas["drawn_fraction"] > 0.2 and canvas["colours"] > 20
    # a click on the last timeline entry moved the replay into that step
    assert out["current"] == str(n - 1) and f"step {n - 1}" in out["clock"]
