"""Scene files: which objects stand on the table, in which piles, where.

A scene is a YAML (``.yaml``/``.yml``) or TOML (``.toml``) file; ``docs/scenarios.md`` is its
reference. Loading validates every field and raises :class:`~pbi.errors.InputError` naming the
file and the field (``objects[2].colour``) with what was expected.

Frames: world x points from the robot's base across the table, z up; the table top is z = 0.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pbi.data import packaged_path
from pbi.errors import InputError, SettingError
from pbi.files import write_text_atomic
from pbi.robot.objects import COLOURS, SIZES, ObjectSpec
from pbi.robot.workcell import (
    MAX_PILE_HEIGHT_M,
    MIN_PILE_GAP_M,
    PILE_REACH_M,
    PILE_REGION,
    in_pile_region,
)

#: the paper's test scene, shipped with pbi (``--scenario paper_clearance``)
PAPER_SCENE = packaged_path("scenarios", "paper_clearance.yaml")

#: pile positions used when a pile gives no ``at``, in order
DEFAULT_SLOTS = ((0.55, -0.25), (0.55, 0.0), (0.55, 0.25), (0.40, -0.12), (0.40, 0.12),
                 (0.40, 0.34), (0.40, -0.34))


@dataclass(frozen=True)
class Pile:
    """Objects stacked bottom to top at a table position (world x, y in m)."""

    objects: tuple[str, ...]
    xy: tuple[float, float]


@dataclass(frozen=True)
class PoseNoise:
    """Random perturbation of the nominal poses: uniform x/y offset and yaw."""

    xy_m: float = 0.0
    yaw_rad: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class ObjectPose:
    """Initial pose of an object: its centre (world, m) and its yaw about z (rad)."""

    pos: tuple[float, float, float]
    yaw: float


@dataclass(frozen=True)
class Scene:
    name: str
    objects: tuple[ObjectSpec, ...]
    piles: tuple[Pile, ...]
    pose_noise: PoseNoise = field(default_factory=PoseNoise)
    description: str = ""

    def object(self, object_id: str) -> ObjectSpec:
        for o in self.objects:
            if o.id == object_id:
                return o
        known = ", ".join(o.id for o in self.objects)
        raise InputError(f"scene {self.name}", f"no object '{object_id}' (objects: {known})")

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(o.id for o in self.objects)

    def initial_poses(self) -> dict[str, ObjectPose]:
        """Object poses at the start: stacked per pile, perturbed by ``pose_noise``."""
        rng = np.random.default_rng(self.pose_noise.seed)
        poses: dict[str, ObjectPose] = {}
        for pile in self.piles:
            z = 0.0
            for oid in pile.objects:
                o = self.object(oid)
                dx, dy = rng.uniform(-1, 1, 2) * self.pose_noise.xy_m
                yaw = float(rng.uniform(-1, 1) * self.pose_noise.yaw_rad)
                poses[oid] = ObjectPose((pile.xy[0] + dx, pile.xy[1] + dy, z + o.height_m / 2),
                                        yaw)
                z += o.height_m
        return poses

    def to_dict(self) -> dict:
        out: dict = {"name": self.name}
        if self.description:
            out["description"] = self.description
        objs = []
        for o in self.objects:
            d = {"id": o.id, "size": o.size, "colour": o.colour, "texture_seed": o.texture_seed}
            _, r, h = SIZES[o.size]
            if not math.isclose(o.radius_m, r):
                d["radius_m"] = o.radius_m
            if not math.isclose(o.height_m, h):
                d["height_m"] = o.height_m
            objs.append(d)
        out["objects"] = objs
        out["piles"] = [{"at": [round(p.xy[0], 4), round(p.xy[1], 4)], "objects": list(p.objects)}
                        for p in self.piles]
        n = self.pose_noise
        if n.xy_m or n.yaw_rad:
            out["pose_noise"] = {"xy_m": n.xy_m, "yaw_rad": n.yaw_rad, "seed": n.seed}
        return out


_TOP_FIELDS = {"name", "description", "objects", "piles", "pose_noise"}
_OBJECT_FIELDS = {"id", "size", "colour", "texture_seed", "radius_m", "height_m"}
_PILE_FIELDS = {"objects", "at"}
_NOISE_FIELDS = {"xy_m", "yaw_rad", "seed"}


def _check_fields(where: str, obj: object, allowed: set[str], required: set[str]) -> None:
    if not isinstance(obj, dict):
        raise InputError(where, f"expected a mapping with fields {sorted(allowed)}, "
                                f"got {type(obj).__name__}")
    unknown = sorted(set(obj) - allowed)
    if unknown:
        raise InputError(f"{where}.{unknown[0]}" if where else unknown[0],
                         f"unknown field (allowed: {', '.join(sorted(allowed))})")
    for r in sorted(required):
        if r not in obj:
            raise InputError(f"{where}.{r}" if where else r, "required field is missing")


def _number(where: str, v: object, positive: bool = False, minimum: float | None = None) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(where, f"expected a number, got {v!r}")
    if positive and v <= 0:
        raise InputError(where, f"expected a positive number, got {v!r}")
    if minimum is not None and v < minimum:
        raise InputError(where, f"expected a number >= {minimum}, got {v!r}")
    return float(v)


def _integer(where: str, v: object) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise InputError(where, f"expected an integer, got {v!r}")
    return v


def scene_from_dict(data: Any, source: str = "<scene>") -> Scene:
    """Validate a parsed scene document; errors name ``source`` and the field."""
    _check_fields(source, data, _TOP_FIELDS, {"objects", "piles"})
    w = source + ":"
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise InputError(f"{w} name", f"expected a string, got {name!r}")
    desc = data.get("description", "")
    if not isinstance(desc, str):
        raise InputError(f"{w} description", f"expected a string, got {desc!r}")
    raw_objects = data["objects"]
    if not isinstance(raw_objects, list) or not raw_objects:
        raise InputError(f"{w} objects", "expected a non-empty list of objects")
    objects: list[ObjectSpec] = []
    seen: set[str] = set()
    for k, o in enumerate(raw_objects):
        objects.append(_object_spec(f"{w} objects[{k}]", o, k, seen))
    by_id = {o.id: o for o in objects}

    raw_piles = data["piles"]
    if not isinstance(raw_piles, list) or not raw_piles:
        raise InputError(f"{w} piles", "expected a non-empty list of piles")
    placed: dict[str, int] = {}
    piles = [_pile(f"{w} piles[{k}]", p, k, by_id, placed) for k, p in enumerate(raw_piles)]
    missing = [o.id for o in objects if o.id not in placed]
    if missing:
        raise InputError(f"{w} piles", f"object '{missing[0]}' is in no pile; every object "
                                       "must stand in exactly one pile")
    _check_gaps(w, piles, by_id)
    noise = _pose_noise(w, data["pose_noise"]) if "pose_noise" in data else PoseNoise()
    return Scene(name, tuple(objects), tuple(piles), noise, desc)


def _object_spec(where: str, o: Any, k: int, seen: set[str]) -> ObjectSpec:
    """Object ``k`` of a scene document (its id added to ``seen``)."""
    _check_fields(where, o, _OBJECT_FIELDS, {"id", "size", "colour"})
    oid = o["id"]
    if not isinstance(oid, str) or not oid or not (oid[0].islower() or oid[0].isdigit()) \
            or not oid.replace("_", "").isalnum():
        raise InputError(f"{where}.id", "expected a name of lower-case letters, digits and _"
                                        f" starting with a lower-case letter or digit, got "
                                        f"{oid!r}")
    if oid in seen:
        raise InputError(f"{where}.id", f"duplicate object id '{oid}'")
    if oid == "t":
        raise InputError(f"{where}.id", "'t' is reserved for the table")
    seen.add(oid)
    size = o["size"]
    if size not in SIZES:
        raise InputError(f"{where}.size", f"expected one of {sorted(SIZES)}, got {size!r}")
    colour = o["colour"]
    if colour not in COLOURS:
        raise InputError(f"{where}.colour",
                         f"expected one of {sorted(COLOURS)}, got {colour!r}")
    seed = _integer(f"{where}.texture_seed", o.get("texture_seed", k + 1))
    _, r0, h0 = SIZES[size]
    r = _number(f"{where}.radius_m", o.get("radius_m", r0), positive=True)
    h = _number(f"{where}.height_m", o.get("height_m", h0), positive=True)
    if not 0.01 <= r <= 0.045:
        raise InputError(f"{where}.radius_m", f"expected 0.01..0.045 m (the hand's span), "
                                              f"got {r}")
    if not 0.02 <= h <= 0.2:
        raise InputError(f"{where}.height_m", f"expected 0.02..0.2 m, got {h}")
    return ObjectSpec(oid, size, colour, seed, r, h)


def _pile(where: str, p: Any, k: int, by_id: dict[str, ObjectSpec],
          placed: dict[str, int]) -> Pile:
    """Pile ``k`` of a scene document (its objects entered in ``placed``: id -> pile)."""
    _check_fields(where, p, _PILE_FIELDS, {"objects"})
    ids = p["objects"]
    if not isinstance(ids, list) or not ids:
        raise InputError(f"{where}.objects", "expected a non-empty list of object ids, "
                                             "bottom to top")
    for j, oid in enumerate(ids):
        if oid not in by_id:
            raise InputError(f"{where}.objects[{j}]", f"unknown object id {oid!r}")
        if oid in placed:
            raise InputError(f"{where}.objects[{j}]",
                             f"object '{oid}' is already in piles[{placed[oid]}]; an object "
                             "stands in one pile only")
        placed[oid] = k
    if "at" in p:
        at = p["at"]
        if not isinstance(at, list) or len(at) != 2:
            raise InputError(f"{where}.at", f"expected [x, y] in metres, got {at!r}")
        xy = (_number(f"{where}.at[0]", at[0]), _number(f"{where}.at[1]", at[1]))
        if not in_pile_region(xy):
            (x0, x1), (y0, y1) = PILE_REGION
            raise InputError(f"{where}.at", f"{list(xy)} is outside the reachable region "
                                            f"x in [{x0}, {x1}], y in [{y0}, {y1}], at most "
                                            f"{PILE_REACH_M} m from the robot's base")
    else:
        if k >= len(DEFAULT_SLOTS):
            raise InputError(f"{where}.at", "required when there are more than "
                                            f"{len(DEFAULT_SLOTS)} piles")
        xy = DEFAULT_SLOTS[k]
    height = sum(by_id[i].height_m for i in ids)
    if height > MAX_PILE_HEIGHT_M:
        raise InputError(f"{where}.objects",
                         f"pile is {height:.2f} m high; at most {MAX_PILE_HEIGHT_M} m")
    return Pile(tuple(ids), xy)


def _check_gaps(w: str, piles: list[Pile], by_id: dict[str, ObjectSpec]) -> None:
    """Every two piles at least their radii and the fingers' gap apart."""
    for a in range(len(piles)):
        for b in range(a):
            ra = max(by_id[i].radius_m for i in piles[a].objects)
            rb = max(by_id[i].radius_m for i in piles[b].objects)
            d = math.dist(piles[a].xy, piles[b].xy)
            if d < ra + rb + MIN_PILE_GAP_M:
                raise InputError(f"{w} piles[{a}].at", f"too close to piles[{b}] ({d:.3f} m "
                                 f"between centres; at least {ra + rb + MIN_PILE_GAP_M:.3f} m "
                                 "leaves room for the fingers)")


def _pose_noise(w: str, n: Any) -> PoseNoise:
    """The ``pose_noise`` section of a scene document."""
    _check_fields(f"{w} pose_noise", n, _NOISE_FIELDS, set())
    noise = PoseNoise(_number(f"{w} pose_noise.xy_m", n.get("xy_m", 0.0), minimum=0.0),
                      _number(f"{w} pose_noise.yaw_rad", n.get("yaw_rad", 0.0), minimum=0.0),
                      _integer(f"{w} pose_noise.seed", n.get("seed", 0)))
    if noise.xy_m > 0.03:
        raise InputError(f"{w} pose_noise.xy_m", f"expected at most 0.03 m, got {noise.xy_m}")
    return noise


def load_scene(path: str | os.PathLike) -> Scene:
    """Read and validate a scene file (YAML or TOML)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(str(path), "scene file not found")
    text = path.read_text()
    try:
        if path.suffix == ".toml":
            data = tomllib.loads(text)
        elif path.suffix in (".yaml", ".yml"):
            data = yaml.safe_load(text)
        else:
            raise InputError(str(path), "expected a .yaml, .yml or .toml scene file")
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = f" line {mark.line + 1}" if mark is not None else ""
        raise InputError(f"{path}{line}", f"not valid YAML: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(str(path), f"not valid TOML: {exc}") from None
    return scene_from_dict(data, str(path))


def save_scene(scene: Scene, path: str | os.PathLike) -> None:
    """Write a scene as YAML, atomically."""
    path = Path(path)
    header = "# pbi scene file; see docs/scenarios.md\n"
    text = header + yaml.safe_dump(scene.to_dict(), sort_keys=False, default_flow_style=None)
    write_text_atomic(path, text)


def _random_objects(n_objects: int, rng: np.random.Generator) -> list[ObjectSpec]:
    objects = []
    counts = {"red": 0, "green": 0}
    for _ in range(n_objects):
        colour = "red" if rng.random() < 0.5 else "green"
        size = "big" if rng.random() < 0.6 else "small"
        counts[colour] += 1
        _, r, h = SIZES[size]
        objects.append(ObjectSpec(f"{colour[0]}{counts[colour]}", size, colour,
                                  int(rng.integers(1, 10**6)), r, h))
    return objects


def colour_pile_heights(objects: Iterable[ObjectSpec]) -> dict[str, float]:
    """Colour -> the height (m) of all the objects of that colour stacked: the pile the
    clearance goal asks for."""
    out: dict[str, float] = {}
    for o in objects:
        out[o.colour] = out.get(o.colour, 0.0) + o.height_m
    return out


def random_scene(n_objects: int, seed: int, max_height: int = 3,
                 buildable_m: float | None = None) -> Scene:
    """A random valid scene of ``n_objects`` (both sizes and colours, piles up to ``max_height``).

    Pile positions are drawn in :func:`in_pile_region` by rejection so that neighbouring piles leave
    room for the fingers. With ``buildable_m``, the objects' colours and sizes are drawn again
    until every colour's objects stacked are at most that high (:func:`colour_pile_heights`:
    the clearance goal is then a pile the robot may build).
    """
    if not 1 <= n_objects <= 12:
        raise SettingError("n_objects", f"expected 1..12 objects, got {n_objects}")
    rng = np.random.default_rng(seed)
    objects = _random_objects(n_objects, rng)
    if buildable_m is not None:
        for _ in range(100_000):
            if max(colour_pile_heights(objects).values()) <= buildable_m + 1e-9:
                break
            objects = _random_objects(n_objects, rng)
        else:
            raise SettingError("n_objects", f"no colours and sizes of {n_objects} objects stack "
                                            f"within {buildable_m} m per colour")
    order = list(rng.permutation(n_objects))
    piles_ids: list[list[str]] = []
    while order:
        k = int(rng.integers(1, min(max_height, len(order)) + 1))
        piles_ids.append([objects[i].id for i in order[:k]])
        order = order[k:]
    (x0, x1), (y0, y1) = PILE_REGION
    by_id = {o.id: o for o in objects}
    for _attempt in range(200):
        xys: list[tuple[float, float]] = []
        for ids in piles_ids:
            r = max(by_id[i].radius_m for i in ids)
            for _ in range(500):
                xy = (float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1)))
                if in_pile_region(xy) and all(
                        math.dist(xy, q) >= r + 0.045 + MIN_PILE_GAP_M for q in xys):
                    xys.append(xy)
                    break
            else:
                break
        if len(xys) == len(piles_ids):
            piles = tuple(Pile(tuple(ids), (round(x, 4), round(y, 4)))
                          for ids, (x, y) in zip(piles_ids, xys, strict=True))
            scene = Scene(f"random_{n_objects}_{seed}", tuple(objects), piles)
            return scene_from_dict(scene.to_dict(), scene.name)
    raise SettingError("n_objects", f"could not place {len(piles_ids)} piles on the table")
