"""The run report: one static page, ``report.html``, built from a run folder's files alone.

``build_report(run_dir)`` reads ``summary.json``, ``steps.jsonl`` and what the run recorded
(:mod:`pbi.report.record`), draws the paper's figures for every action into ``report/``
(:mod:`pbi.report.figures`) and writes ``report.html``. The page needs no network: its style,
its script, three.js (copied from ``web/node_modules``, which ``make setup`` fills with
``npm ci``) and the 3-D replay's data are inline; the video and the figures are files of the run
folder, referred to by relative paths. It shows

- the verdict: outcome, whether the goal holds, the actions, the run's timings;
- the video (``video.mp4``) and the 3-D replay (three.js, from ``replay/``), scrubbable;
- a timeline with one entry per step of ``steps.jsonl`` (the start is not a step): the perceived
  state drawn as piles, the planner's decision (action, best sequence, value, and whatever
  else the planner's answer holds), the motor result (success or reason, timings);
- per step, the outcomes the rules predict for the chosen action with their probabilities
  (the covering NID rule of :func:`pbi.symbols.likelihood.covering_rule`, or the default rule)
  and which of them the next perceived state shows, when the run's rules file can be read;
  and the figures: stereo matches of the observation behind the step's state (Fig. 2), the
  plan's start and end postures (Fig. 3), AICO's cost against wall time (Fig. 4), the tactile
  signals (Fig. 5);
- the final state.

Bad or missing files give an :class:`~pbi.errors.InputError` naming the file; a run without
recordings (a symbolic run, ``--no-video``) gets a page without what it lacks.
"""

from __future__ import annotations

import base64
import html
import json
import logging
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from pbi.agent.loop import LOOK
from pbi.data import find_file
from pbi.errors import InputError, PbiError
from pbi.files import read_json, write_text_atomic
from pbi.report import figures
from pbi.report.record import OBJECTS_FILE, REPLAY_DIR, RESET, read_step
from pbi.report.replay import GEOMETRY_FILE, TRAJECTORY_FILE
from pbi.symbols.likelihood import covering_rule, outcome_gives
from pbi.symbols.literal import parse_atom
from pbi.symbols.rules import RuleSet, load_rules
from pbi.symbols.state import State

log = logging.getLogger(__name__)

REPORT_FILE = "report.html"
FIGURES_DIR = "report"
#: where ``make setup`` installs the page's npm packages (``npm ci --prefix web``)
WEB_MODULES_ENV = "PBI_WEB_MODULES"
_CORE_IMPORT = "'./three.core.js'"
COLOURS = {1: ("red", "#c8201e"), 2: ("green", "#1f9b34")}
SIZES = {1: "small", 2: "big"}


class MissingWebModules(PbiError):
    """three.js is not where the report build copies it from."""


def web_modules() -> Path:
    """The ``node_modules`` folder holding three.js: ``$PBI_WEB_MODULES``, else the
    repository's ``web/node_modules``."""
    env = os.environ.get(WEB_MODULES_ENV)
    if env:
        return Path(env)
    return Path(__file__).resolve().parents[2] / "web" / "node_modules"


def three_sources(modules: Path | None = None) -> tuple[str, str]:
    """(three.core.js, three.module.js) of the installed three.js."""
    build = (modules or web_modules()) / "three" / "build"
    core, module = build / "three.core.js", build / "three.module.js"
    if not (core.exists() and module.exists()):
        raise MissingWebModules(
            f"three.js is missing: expected {module} (and three.core.js beside it). Run "
            f"`make setup` (it runs `npm ci --prefix web`), or point ${WEB_MODULES_ENV} at a "
            f"node_modules folder holding the package three")
    module_text = module.read_text(encoding="utf-8")
    if _CORE_IMPORT not in module_text:
        raise MissingWebModules(f"{module}: no import of {_CORE_IMPORT}; the report expects "
                                f"three's split build (package.json pins three ~0.187)")
    return core.read_text(encoding="utf-8"), module_text


# ------------------------------------------------------------------ reading the run
@dataclass(frozen=True)
class RunLogs:
    """A run folder's logs: the summary (None while the run is unfinished), the reset line,
    the step lines of ``steps.jsonl``, the look lines (each with ``after``: the number of step
    lines before it) and the scene's objects (None for a symbolic run)."""

    folder: Path
    summary: dict | None
    reset: dict | None
    steps: tuple[dict, ...]
    objects: tuple[dict, ...] | None
    looks: tuple[dict, ...] = ()


def read_run(run_dir: str | os.PathLike) -> RunLogs:
    folder = Path(run_dir)
    if not folder.is_dir():
        raise InputError(str(folder), "not a run folder (no such folder)")
    path = folder / "steps.jsonl"
    if not path.exists():
        raise InputError(str(path), "missing: a run folder holds steps.jsonl (pbi agent)")
    reset: dict | None = None
    steps: list[dict] = []
    looks: list[dict] = []
    for n, line in enumerate(path.read_text().splitlines(), 1):
        if not line.strip():
            continue
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as exc:
            raise InputError(f"{path}:{n}", f"not valid JSON: {exc.msg}") from exc
        if not isinstance(obj, dict) or "step" not in obj or "state" not in obj:
            raise InputError(f"{path}:{n}", "expected a step object with 'step' and 'state'")
        if obj["step"] == RESET:
            reset = obj
        elif obj["step"] == LOOK:
            looks.append({**obj, "after": len(steps)})
        elif isinstance(obj["step"], int):
            steps.append(obj)
        else:
            raise InputError(f"{path}:{n}", f"step: expected an integer, 'reset' or 'look', "
                                            f"got {obj['step']!r}")
    summary = read_json(folder / "summary.json") if (folder / "summary.json").exists() else None
    objects = read_json(folder / OBJECTS_FILE) if (folder / OBJECTS_FILE).exists() else None
    return RunLogs(folder, summary, reset, tuple(steps), tuple(objects) if objects else None,
                   tuple(looks))


# ------------------------------------------------------------------ pieces of the page
def _e(v: object) -> str:
    return html.escape(str(v), quote=True)


def _num(v: object, digits: int = 2, unit: str = "") -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, (int, float)):
        return f"{v:.{digits}f}{unit}"
    return _e(v)


def piles(state_json: dict) -> dict:
    """The piles of a relational state: ``piles`` (lists bottom to top), ``held``, ``out``
    (lost objects), ``loose`` (on nothing known), and per object ``colour``, ``size`` and
    ``upright``."""
    st = State.from_json(state_json, "state")
    below: dict[str, str] = {}
    held, out, upright = [], [], set()
    tables = {a.args[0] for a in st.facts if a.name == "table"}
    for a in st.facts:
        if a.name == "on" and len(a.args) == 2:
            below[a.args[0]] = a.args[1]
        elif a.name == "inhand":
            held.append(a.args[0])
        elif a.name == "out":
            out.append(a.args[0])
        elif a.name == "upright":
            upright.add(a.args[0])
    above: dict[str, list[str]] = {}
    for x, y in below.items():
        above.setdefault(y, []).append(x)
    objs = [o for o in st.objects if o not in tables]
    stacks, placed = [], set()
    for bottom in sorted(x for x in objs if below.get(x) in tables):
        stack, frontier = [], [bottom]
        while frontier:
            x = frontier.pop(0)
            if x in placed:
                continue
            placed.add(x)
            stack.append(x)
            frontier += sorted(above.get(x, []))
        stacks.append(stack)
    loose = [o for o in objs if o not in placed and o not in held and o not in out]
    values = {str(k): v for k, v in st.values.items()}
    info = {o: {"colour": values.get(f"colour({o})"), "size": values.get(f"size({o})"),
                "upright": o in upright} for o in objs}
    return {"piles": stacks, "held": sorted(held), "out": sorted(out), "loose": sorted(loose),
            "objects": info}


def piles_svg(state_json: dict, width: int | None = None) -> str:
    """The state drawn as piles on a table line, the held object beside a hand."""
    p = piles(state_json)
    info = p["objects"]
    dims = {2: (40, 26), 1: (30, 21)}

    def block(o: str, x: float, y: float) -> tuple[str, float]:
        w, h = dims.get(info[o]["size"], (34, 23))
        colour = COLOURS.get(info[o]["colour"], ("unknown", "#888"))[1]
        dash = "" if info[o]["upright"] else ' stroke-dasharray="3 2"'
        title = (f"{o}: {SIZES.get(info[o]['size'], '?')} "
                 f"{COLOURS.get(info[o]['colour'], ('?',))[0]}"
                 + ("" if info[o]["upright"] else ", not upright"))
        return (f'<g><title>{_e(title)}</title><rect x="{x - w / 2:.1f}" y="{y - h:.1f}" '
                f'width="{w}" height="{h}" rx="3" fill="{colour}" stroke="#222"{dash}/>'
                f'<text x="{x:.1f}" y="{y - h / 2 + 4:.1f}" text-anchor="middle">{_e(o)}</text>'
                f'</g>', h)

    col, base = 52, 112
    parts, x = [], 30.0
    for stack in p["piles"]:
        y: float = base
        for o in stack:
            svg, h = block(o, x, y)
            parts.append(svg)
            y -= h
        x += col
    table_end = max(x - col / 2, 60)
    parts.insert(0, f'<line x1="4" y1="{base}" x2="{table_end:.0f}" y2="{base}" '
                    f'class="table"/>')
    if p["held"]:
        x += 6
        parts.append(f'<path d="M{x - 24} 22 v-10 h48 v10" class="hand"/>'
                     f'<text x="{x}" y="9" text-anchor="middle" class="note">hand</text>')
        y = 50
        for o in p["held"]:
            svg, h = block(o, x, y)
            parts.append(svg)
            y += h
        x += col
    notes = []
    if p["out"]:
        notes.append("lost: " + ", ".join(p["out"]))
    if p["loose"]:
        notes.append("on nothing known: " + ", ".join(p["loose"]))
    for k, n in enumerate(notes):
        parts.append(f'<text x="4" y="{base + 16 + 13 * k}" class="note">{_e(n)}</text>')
    w = width or int(max(x, 120))
    h = base + 8 + 13 * len(notes)
    return (f'<svg class="piles" viewBox="0 0 {w} {h}" width="{w}" height="{h}" '
            f'role="img" aria-label="perceived state">{"".join(parts)}</svg>')


def predicted_outcomes(rules: RuleSet, state_json: dict, action: str,
                       next_json: dict | None) -> dict:
    """The outcomes the rules give ``action`` in ``state`` with their probabilities, and
    whether the next state shows each (the noise outcome covers any other successor)."""
    state = State.from_json(state_json, "state")
    nxt = State.from_json(next_json, "next") if next_json else None
    cover = covering_rule(rules, state, parse_atom(action, "action"))
    if cover is None:
        same = nxt is not None and nxt.facts == state.facts
        return {"rule": "default rule (no unique covering rule)",
                "outcomes": [{"p": 1.0 - rules.default_p_noise, "changes": "no change",
                              "seen": same},
                             {"p": rules.default_p_noise, "changes": "noise (anything)",
                              "seen": nxt is not None and not same}]}
    rule, binding = cover
    rows, any_seen = [], False
    for o in rule.outcomes:
        seen = nxt is not None and outcome_gives(o, binding, state, nxt)
        any_seen |= seen
        changes = ", ".join(str(c.substitute(binding)) for c in o.changes)
        rows.append({"p": o.p, "changes": changes or "no change", "seen": seen})
    rows.append({"p": rule.p_noise, "changes": "noise (anything)",
                 "seen": nxt is not None and not any_seen})
    return {"rule": f"{rule.action} with context "
                    f"{', '.join(str(c) for c in rule.context) or '(none)'}; "
                    f"{', '.join(f'{k}={v}' for k, v in binding.items())}",
            "outcomes": rows}


def _table(rows: list[tuple[str, str]], cls: str = "kv") -> str:
    return (f'<table class="{cls}">'
            + "".join(f"<tr><th>{_e(k)}</th><td>{v}</td></tr>" for k, v in rows)
            + "</table>")


def _result_badge(step: dict) -> str:
    if step.get("action") is None:
        return '<span class="badge none">no action</span>'
    res = step.get("result") or {}
    if res.get("not_attempted"):
        return '<span class="badge warn">not attempted</span>'
    ok = res.get("success")
    if ok is None:
        return '<span class="badge info">done</span>'
    return ('<span class="badge ok">success</span>' if ok else
            f'<span class="badge fail">{_e(res.get("reason") or "failed")}</span>')


def _decision(decision: dict) -> str:
    rows = []
    plan = decision.get("plan") or []
    if plan:
        chips = "".join(f'<span class="chip{" first" if i == 0 else ""}">{_e(a)}</span>'
                        for i, a in enumerate(plan))
        rows.append(("best sequence", f'<span class="plan">{chips}</span>'))
    rows.append(("value", _num(decision.get("value"), 3)))
    rows.append(("planning time", _num(decision.get("time_s"), 3, " s")))
    if decision.get("reason"):
        rows.append(("reason", _e(decision["reason"])))
    for k, v in decision.items():  # anything more the planner answered
        if k not in ("action", "plan", "value", "time_s", "reason"):
            rows.append((k, f"<code>{_e(json.dumps(v))}</code>"))
    return _table(rows)


def _motor(step: dict) -> str:
    res, tim = step.get("result") or {}, step.get("timings") or {}
    if step.get("action") is None:
        return ""
    rows = [("executor", _e(res.get("executor", "–")))]
    if "success" in res:
        rows.append(("success", _num(res.get("success"))))
    if res.get("reason"):
        rows.append(("reason", _e(res["reason"])))
    if res.get("not_attempted"):
        rows.append(("not attempted", _e(res["not_attempted"])))
    if res.get("error"):
        rows.append(("error", _e(res["error"])))
    for key, label in (("compute_s", "motor planning"), ("execution_s", "execution (sim)"),
                       ("perceive_s", "perception"), ("sim_s", "simulated time")):
        if key in res:
            rows.append((label, _num(res[key], 2, " s")))
    rows.append(("step wall time", f"plan {_num(tim.get('plan_s'), 3, ' s')}, act "
                                   f"{_num(tim.get('act_s'), 1, ' s')}"))
    det = res.get("details") or {}
    plan = det.get("plan") or {}
    if plan:
        n = plan.get("sweeps")
        rows.append(("AICO", f"{_e(plan.get('reason'))}, {n} sweep{'' if n == 1 else 's'} in "
                             f"{_num(plan.get('time_s'), 2, ' s')}, min clearance "
                             f"{_num((plan.get('min_clearance_m') or 0) * 100, 1, ' cm')}"))
    skip = {"plan"}
    extra = ", ".join(f"{k} {_e(json.dumps(v))}" for k, v in det.items() if k not in skip)
    if extra:
        rows.append(("details", f"<small>{extra}</small>"))
    return _table(rows)


def _outcomes_html(pred: dict | None) -> str:
    if pred is None:
        return ""
    rows = "".join(f'<tr class="{"seen" if r["seen"] else ""}"><td>{r["p"]:.3f}</td>'
                   f'<td>{_e(r["changes"])}</td><td>{"✔ observed" if r["seen"] else ""}</td>'
                   f'</tr>' for r in pred["outcomes"])
    return (f'<div class="outcomes"><h4>Predicted outcomes</h4><p class="rule">{_e(pred["rule"])}'
            f'</p><table class="grid"><tr><th>P</th><th>changes</th><th>next state</th></tr>'
            f'{rows}</table></div>')


def _figure(path: Path | None, run_dir: Path, caption: str, cls: str = "") -> str:
    if path is None:
        return ""
    rel = path.relative_to(run_dir).as_posix()
    return (f'<figure class="{cls}"><a href="{_e(rel)}"><img src="{_e(rel)}" alt="{_e(caption)}"'
            f' loading="lazy"></a><figcaption>{_e(caption)}</figcaption></figure>')


# ------------------------------------------------------------------ the replay's data
def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a, np.float32).tobytes()).decode()


def replay_data(run_dir: Path) -> dict | None:
    """The 3-D replay's geometry and trajectory for the page (arrays as base64 float32)."""
    folder = run_dir / REPLAY_DIR
    if not (folder / GEOMETRY_FILE).exists() or not (folder / TRAJECTORY_FILE).exists():
        return None
    geometry = read_json(folder / GEOMETRY_FILE)
    try:
        with np.load(folder / TRAJECTORY_FILE) as z:
            t, bodies, pos, quat = z["time_s"], z["bodies"], z["pos"], z["quat"]
    except (OSError, KeyError, ValueError) as exc:
        raise InputError(str(folder / TRAJECTORY_FILE), f"not a replay trajectory: {exc}") \
            from exc
    return {"geometry": geometry, "frames": int(len(t)), "bodies": bodies.tolist(),
            "time_s": _b64(t), "pos": _b64(pos), "quat": _b64(quat)}


def _json_script(obj: Any, element_id: str) -> str:
    text = json.dumps(obj, separators=(",", ":")).replace("</", "<\\/")
    return f'<script type="application/json" id="{element_id}">{text}</script>'


def _asset(name: str) -> str:
    return resources.files("pbi.report").joinpath("assets", name).read_text(encoding="utf-8")


# ------------------------------------------------------------------ the page
def _verdict(logs: RunLogs) -> str:
    s = logs.summary
    if s is None:
        return ('<div class="verdict unfinished"><h2>Unfinished run</h2><p>No summary.json: '
                f'the run stopped after {len(logs.steps)} steps.</p></div>')
    ok = s.get("goal_reached")
    tim = s.get("timings") or {}
    cls = "reached" if ok else "missed"
    head = ("The goal holds" if ok else "The goal does not hold") + " on the perceived state"
    rows = [("outcome", _e(s.get("outcome"))), ("actions", _e(", ".join(s.get("actions") or [])
                                                            or "–")),
            ("steps", _e(s.get("steps"))),
            ("wall time", f"{_num(tim.get('wall_s'), 1, ' s')} (planning "
                          f"{_num(tim.get('plan_s_total'), 2, ' s')}, acting "
                          f"{_num(tim.get('act_s_total'), 1, ' s')})")]
    if s.get("reason"):
        rows.append(("planner's reason", _e(s["reason"])))
    for key in ("scenario", "rules", "seed", "executor", "planner"):
        if key in s:
            rows.append((key, _e(s[key])))
    if "goal" in s:
        rows.append(("goal", f"<code>{_e(json.dumps(s['goal']))}</code>"))
    return f'<div class="verdict {cls}"><h2>{_e(head)}</h2>{_table(rows)}</div>'


def _load_rules(logs: RunLogs) -> tuple[RuleSet | None, str | None]:
    path = (logs.summary or {}).get("rules")
    if not path:
        return None, "the summary names no rules file"
    p = Path(path)
    if not p.is_absolute() and not p.exists() and (logs.folder / path).exists():
        p = logs.folder / path
    try:
        if not p.exists():  # moved since the run: the packaged rule set of that name
            p = find_file("rules", p.name, "summary.json: rules")
        return load_rules(p), None
    except PbiError as exc:
        return None, f"the rules could not be read ({exc})"


def build_report(run_dir: str | os.PathLike, modules: Path | None = None) -> Path:
    """Write ``report.html`` (and its figures in ``report/``) for the run folder."""
    t_start = time.perf_counter()
    logs = read_run(run_dir)
    folder = logs.folder
    core, module = three_sources(modules)
    fig_dir = folder / FIGURES_DIR
    shutil.rmtree(fig_dir, ignore_errors=True)
    specs = figures.specs_of(list(logs.objects)) if logs.objects else {}
    rules, rules_note = _load_rules(logs)

    problems: list[str] = []

    def draw(fn: Callable[..., Path | None], *args: Any) -> Path | None:
        try:
            return fn(*args)
        except Exception as exc:  # a figure that cannot be drawn leaves the page without it
            log.warning("%s: %s not drawn: %s", folder, args[-1].name, exc)
            problems.append(f"{args[-1].name}: {exc}")
            return None

    def fig2(label: int | str) -> Path | None:
        return draw(figures.stereo_matches, folder, label, specs,
                    figures.figure_path(fig_dir, f"fig2_{label}")) if specs else None

    postures = figures.PostureFigures(specs) if specs else None
    timeline, articles, marks = [], [], []
    initial = logs.reset["state"] if logs.reset else None
    if initial is not None:
        timeline.append(f'<li class="start" data-t0="0"><div class="head">start</div>'
                        f'{piles_svg(initial)}<div class="act">perceived</div></li>')
    def looks_after(count: int) -> None:
        for lk in logs.looks:
            if lk["after"] == count:
                timeline.append(
                    f'<li class="look"><div class="head">look: {_e(lk.get("view", "?"))}</div>'
                    f'{piles_svg(lk["state"])}<div class="act" title="{_e(lk.get("why", ""))}">'
                    f'{_e(lk.get("why") or "looked again")}</div></li>')

    looks_after(0)
    try:
        for n_step, st in enumerate(logs.steps, 1):
            k = st["step"]
            rec = read_step(folder, k) or {}
            t0, t1 = rec.get("t_begin_s"), rec.get("t_end_s")
            action = st.get("action")
            marks.append({"step": k, "action": action, "t0": t0, "t1": t1})
            timeline.append(
                f'<li class="step" data-step="{k}" data-t0="{"" if t0 is None else round(t0, 3)}">'
                f'<div class="head">step {k} {_result_badge(st)}</div>{piles_svg(st["state"])}'
                f'<div class="act">{_e(action or "no action")}</div></li>')
            looks_after(n_step)
            plan = ((st.get("result") or {}).get("details") or {}).get("plan") or {}
            label = f"{'reach' if (action or '').startswith('grab') else 'place'} for {action}"
            figs = [_figure(fig2(RESET if k == 0 else k - 1), folder,
                            "Fig. 2 — stereo matches of the observation behind this state", "wide"),
                    _figure(draw(postures.draw, rec.get("belief_before") or {}, plan,
                                 figures.figure_path(fig_dir, f"fig3_{k}"))
                            if postures else None, folder,
                            "Fig. 3 — the plan's start and end postures; close pairs (< 5 cm) "
                            "joined, red inside the margin", "wide"),
                    _figure(draw(figures.costs, plan, label,
                                 figures.figure_path(fig_dir, f"fig4_{k}")),
                            folder, "Fig. 4 — AICO's cost of each sweep against wall time"),
                    _figure(draw(figures.tactile, folder, k,
                                 figures.figure_path(fig_dir, f"fig5_{k}")),
                            folder, "Fig. 5 — fingertip tactile signals (closing for a grab, "
                                    "releasing for a puton)")]
            pred = None
            if action and rules is not None:
                pred = predicted_outcomes(rules, st["state"], action, st.get("next"))
            nxt = st.get("next")
            seek = "" if t0 is None else (f'<button class="seek" data-t0="{round(t0, 3)}">show in '
                                          f'the replay and the video</button>')
            articles.append(
                f'<article class="detail" id="step-{k}"><h3>Step {k}: {_e(action or "no action")} '
                f'{_result_badge(st)}</h3>{seek}<div class="cols">'
                f'<div><h4>Perceived state</h4>{piles_svg(st["state"])}'
                + (f'<h4>Next perceived state</h4>{piles_svg(nxt)}' if nxt else "")
                + f'</div><div><h4>Planner\'s decision</h4>{_decision(st.get("decision") or {})}'
                f'{_outcomes_html(pred)}</div><div><h4>Motor result</h4>{_motor(st)}</div></div>'
                f'<div class="figs">{"".join(f for f in figs if f)}</div></article>')
    finally:
        if postures is not None:
            postures.close()
    final = (logs.summary or {}).get("final_state") or (
        (logs.steps[-1].get("next") or logs.steps[-1]["state"]) if logs.steps else initial)
    acted = [st["step"] for st in logs.steps if st.get("action")]
    last_label = acted[-1] if acted else RESET
    final_fig = _figure(fig2(last_label), folder,
                        "Fig. 2 — stereo matches of the last observation", "wide")
    if final is not None:
        timeline.append(f'<li class="end"><div class="head">end</div>{piles_svg(final)}'
                        f'<div class="act">{_e((logs.summary or {}).get("outcome", "–"))}</div>'
                        f'</li>')
    video = folder / "video.mp4"
    video_html = ('<video id="video" src="video.mp4" controls muted preload="metadata">'
                  '</video>' if video.exists() else
                  '<p class="missing">No video was recorded.</p>')
    replay = replay_data(folder)
    replay_html = ('<div class="replay"><canvas id="replay"></canvas><div class="controls">'
                   '<button id="play">▶</button><input id="scrub" type="range" min="0" '
                   'value="0" step="1"><select id="speed"><option value="1">1×</option>'
                   '<option value="2" selected>2×</option><option value="4">4×</option>'
                   '<option value="8">8×</option></select><span id="clock"></span></div>'
                   '<p class="hint">drag to turn, wheel to zoom; the timeline and the '
                   'video seek it</p></div>' if replay else
                   '<p class="missing">No 3-D replay was recorded (not a simulated run).</p>')
    title = f"pbi run — {Path((logs.summary or {}).get('scenario', folder.name)).stem}"
    rules_html = "" if rules is not None else (
        f'<p class="missing">Predicted outcomes are not shown: {_e(rules_note)}.</p>')
    run_data = {"steps": marks}
    body = (f'<header><h1>{_e(title)}</h1><p>{_e(folder.resolve())}</p></header>'
            f'<section id="verdict">{_verdict(logs)}</section>'
            f'<section id="media"><div class="video">{video_html}</div>{replay_html}</section>'
            f'<section><h2>Timeline</h2><ol id="timeline" class="timeline">'
            f'{"".join(timeline)}</ol></section>'
            f'<section id="steps"><h2>Steps</h2>{rules_html}{"".join(articles)}</section>'
            f'<section id="final"><h2>End</h2>'
            + (piles_svg(final) if final is not None else "") + f'{final_fig}</section>'
            + ('<section id="problems"><h2>Figures not drawn</h2><ul>'
               + "".join(f"<li>{_e(p)}</li>" for p in problems) + "</ul></section>"
               if problems else "")
            + '<footer>Written by <code>pbi report</code> from the run folder\'s files.</footer>')
    three = ""
    if replay:
        three = (f'<script type="text/plain" id="three-core">'
                 f'{base64.b64encode(core.encode()).decode()}</script>'
                 f'<script type="text/plain" id="three-module">'
                 f'{base64.b64encode(module.encode()).decode()}</script>'
                 + _json_script(replay, "replay-data"))
    page = (f'<!DOCTYPE html><html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f'<title>{_e(title)}</title><style>{_asset("report.css")}</style></head>'
            f'<body>{body}{_json_script(run_data, "run-data")}{three}'
            f'<script>{_asset("report.js")}</script></body></html>\n')
    path = folder / REPORT_FILE
    write_text_atomic(path, page)
    log.info("report of %s: %d steps in %.2f s", folder, len(logs.steps),
             time.perf_counter() - t_start)
    return path
