"""Stereo perception: identification precision/recall, 3-D error and stereo pairs per second.

Scenes: the paper's scene and ``--scenes`` random scenes (``random_scene``, ``--min-objects``
to ``--max-objects`` (3..8) objects of both sizes and colours, piles up to 3 high, seeds from
``--seed``). Each scene's objects are
enrolled (not timed), its stereo pair rendered once, and perceived ``--repeats`` times (timed:
keypoints, matching, localisation). Scored against the simulator's ground truth:

- precision: identifications whose centre lies within the object's own radius of the truth,
  over all identifications;
- recall: identified visible objects over visible objects, an object being visible when at least
  75 % of its silhouette shows in both eyes (``recall_half_visible``: at least 50 %);
- error_mm_median / error_mm_p95: 3-D centre error of the correct identifications;
- state_match: fraction of scenes whose relational state from perception equals the one from
  the ground-truth poses of the identified objects;
- pairs_per_s: perceived stereo pairs per second of perception time (wall clock; other jobs on
  the machine slow it down, so ``load_average_1min`` is recorded with it);
- pairs_per_cpu_s: pairs per second of this process's CPU time summed over its threads (what
  one otherwise idle core delivers; with 2 OpenCV threads on 2 idle cores, wall time is lower).
"""

from __future__ import annotations

import argparse
import logging
import os
import time

import numpy as np

from pbi.errors import InputError
from pbi.perception.enrollment import enroll
from pbi.perception.perceiver import StereoPerception
from pbi.progress import tracked
from pbi.sim.perception_truth import VISIBLE_FRACTION, evaluate_scene
from pbi.world.scene import PAPER_SCENE, Scene, load_scene, random_scene
from pbi.world.studio import PhotoStudio

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenes", type=int, default=20, help="random scenes (default 20)")
    parser.add_argument("--min-objects", type=int, default=3,
                        help="fewest objects of a random scene (default 3)")
    parser.add_argument("--max-objects", type=int, default=8,
                        help="most objects of a random scene (default 8, at most 12)")
    parser.add_argument("--repeats", type=int, default=5,
                        help="perceptions of each stereo pair, for timing (default 5)")


def bench_scenes(n_random: int, seed: int, min_objects: int = 3,
                 max_objects: int = 8) -> list[Scene]:
    scenes = [load_scene(PAPER_SCENE)]
    rng = np.random.default_rng(seed)
    for k in range(n_random):
        n = int(rng.integers(min_objects, max_objects + 1))
        scenes.append(random_scene(n, int(seed * 1000 + k)))
    return scenes


def run(args: argparse.Namespace) -> dict:
    if args.scenes < 0 or args.repeats < 1:
        raise InputError("--scenes/--repeats", "expected --scenes >= 0 and --repeats >= 1")
    if not 1 <= args.min_objects <= args.max_objects <= 12:
        raise InputError("--min-objects/--max-objects",
                         "expected 1 <= --min-objects <= --max-objects <= 12")
    t0 = time.perf_counter()
    cache: dict = {}
    n_est = n_false = n_vis = n_vis_hit = n_half = n_half_hit = 0
    n_states = 0
    errors, seconds, cpu, nees = [], [], [], []
    scenes = bench_scenes(args.scenes, args.seed, args.min_objects, args.max_objects)
    for scene in tracked(scenes, "bench vision", args.json, unit="scene"):
        db = enroll(scene.objects, PhotoStudio(), cache=cache)
        res = evaluate_scene(scene, StereoPerception(db), repeats=args.repeats)
        s = res.score
        n_est += len(s.identified) + len(s.false_ids)
        n_false += len(s.false_ids)
        n_vis += len(s.visible)
        n_vis_hit += sum(1 for k in s.visible if k in s.identified)
        half = [k for k, (a, b) in res.fractions.items() if min(a, b) >= 0.5]
        n_half += len(half)
        n_half_hit += sum(1 for k in half if k in s.identified)
        errors += list(s.errors_m.values())
        nees += list(s.nees.values())
        seconds += res.seconds[1:] if len(res.seconds) > 1 else res.seconds
        cpu += res.cpu_seconds[1:] if len(res.cpu_seconds) > 1 else res.cpu_seconds
        n_states += res.state == res.truth_state
        log.info("%s: visible %s, identified %s, false %s", scene.name, s.visible,
                 s.identified, s.false_ids)
    err = np.array(errors) * 1e3
    return {
        "scenes": len(scenes),
        "objects": int(sum(len(s.objects) for s in scenes)),
        "visible": n_vis,
        "visible_fraction_threshold": VISIBLE_FRACTION,
        "identifications": n_est,
        "false_identities": n_false,
        "precision": round(1.0 - n_false / n_est, 4) if n_est else 1.0,
        "recall": round(n_vis_hit / n_vis, 4) if n_vis else 1.0,
        "recall_half_visible": round(n_half_hit / n_half, 4) if n_half else 1.0,
        "error_mm_median": round(float(np.median(err)), 2) if len(err) else None,
        "error_mm_p95": round(float(np.percentile(err, 95)), 2) if len(err) else None,
        # the centres' normalised squared errors under their own covariances (3 expected)
        "nees_mean": round(float(np.mean(nees)), 2) if nees else None,
        "nees_median": round(float(np.median(nees)), 2) if nees else None,
        "state_match": round(n_states / len(scenes), 4) if scenes else 1.0,
        "pairs_per_s": round(len(seconds) / float(np.sum(seconds)), 2),
        "pairs_per_cpu_s": round(len(cpu) / float(np.sum(cpu)), 2),
        "perception_ms_median": round(float(np.median(seconds)) * 1e3, 1),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "wall_s": round(time.perf_counter() - t0, 1),
    }
