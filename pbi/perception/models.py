"""The enrolled object models: SIFT descriptors of every object with their 3-D surface points.

For each object id the database holds the descriptors of the keypoints found in its sample
views (see :mod:`pbi.perception.enrollment`) and, for each descriptor, the point of the
cylinder's surface it lies on, in the object's frame (origin at the cylinder's centre, z along
its axis, x at the texture's seam u = 0). These 3-D points let localisation estimate the
cylinder's centre and axis rather than a point on its visible surface.

File format (NumPy ``.npz``, written atomically): ``format`` = "pbi-vision-db/1", ``meta``
(JSON: object specs in database order, enrollment settings), ``desc`` (N, 128) float32,
``owner`` (N,) int32 index into the objects, ``points`` (N, 3) float64 m, ``view`` (N,) int32.
The settings record the SHA-1 of every enrolled texture (``texture_sha1``), so that a database
made before a texture changed is refused.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pbi.errors import InputError
from pbi.perception.features import DESCRIPTOR_SIZE
from pbi.robot.objects import COLOURS, SIZES, ObjectSpec, object_texture

FORMAT = "pbi-vision-db/1"


@dataclass(frozen=True)
class ModelDatabase:
    """Descriptors of all enrolled objects.

    ``objects`` the enrolled specs (index k is owner k); ``desc`` (N, 128) float32 unit rows;
    ``owner`` (N,) int; ``points`` (N, 3) object-frame surface points (m); ``view`` (N,) the
    sample view each descriptor came from; ``settings`` how the views were made.
    """

    objects: tuple[ObjectSpec, ...]
    desc: np.ndarray
    owner: np.ndarray
    points: np.ndarray
    view: np.ndarray
    settings: dict

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(o.id for o in self.objects)

    def index_of(self, object_id: str) -> int:
        return self.ids.index(object_id)

    def counts(self) -> dict[str, int]:
        """Number of descriptors per object."""
        n = np.bincount(self.owner, minlength=len(self.objects))
        return {o.id: int(c) for o, c in zip(self.objects, n, strict=True)}

    def check_covers(self, objects: Iterable[ObjectSpec], where: str) -> None:
        """Raise :class:`InputError` unless every spec in ``objects`` is enrolled identically."""
        mine = {o.id: o for o in self.objects}
        for o in objects:
            if o.id not in mine:
                raise InputError(where, f"object '{o.id}' is not in the vision database "
                                        f"(enrolled: {', '.join(self.ids)})")
            m = mine[o.id]
            digest = self.settings.get("texture_sha1", {}).get(o.id)
            if ((m.texture_seed, m.colour, m.size) != (o.texture_seed, o.colour, o.size)
                    or (digest is not None and digest != texture_digest(o))):
                raise InputError(where, f"object '{o.id}' was enrolled with a different "
                                        "texture, colour or size; enroll again")


def texture_digest(spec: ObjectSpec) -> str:
    """SHA-1 of the object's texture image: a database knows which textures it was made from."""
    return hashlib.sha1(object_texture(spec).tobytes()).hexdigest()


def save_database(db: ModelDatabase, path: str | os.PathLike) -> None:
    """Write ``db`` to ``path`` (.npz) atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {"objects": [{"id": o.id, "size": o.size, "colour": o.colour,
                         "texture_seed": o.texture_seed, "radius_m": o.radius_m,
                         "height_m": o.height_m} for o in db.objects],
            "settings": db.settings}
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez_compressed(f, format=np.array(FORMAT), meta=np.array(json.dumps(meta)),
                                desc=db.desc.astype(np.float32),
                                owner=db.owner.astype(np.int32),
                                points=db.points.astype(np.float64),
                                view=db.view.astype(np.int32))
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def load_database(path: str | os.PathLike) -> ModelDatabase:
    """Read a database written by :func:`save_database`; errors name the file and field."""
    path = Path(path)
    where = str(path)
    if not path.is_file():
        raise InputError(where, "vision database not found (make one with `pbi vision enroll`)")
    try:
        with np.load(path, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise InputError(where, f"not a pbi vision database (.npz): {exc}") from None
    for key in ("format", "meta", "desc", "owner", "points", "view"):
        if key not in arrays:
            raise InputError(f"{where}: {key}", "required field is missing")
    if str(arrays["format"]) != FORMAT:
        raise InputError(f"{where}: format", f"expected '{FORMAT}', got '{arrays['format']}'")
    try:
        meta = json.loads(str(arrays["meta"]))
    except json.JSONDecodeError as exc:
        raise InputError(f"{where}: meta", f"not valid JSON: {exc}") from None
    if not isinstance(meta, dict) or not isinstance(meta.get("objects"), list):
        raise InputError(f"{where}: meta.objects", "expected a list of object specs")
    objects = []
    for k, o in enumerate(meta["objects"]):
        w = f"{where}: meta.objects[{k}]"
        try:
            spec = ObjectSpec(str(o["id"]), str(o["size"]), str(o["colour"]),
                              int(o["texture_seed"]), float(o["radius_m"]), float(o["height_m"]))
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(w, f"expected id, size, colour, texture_seed, radius_m, height_m: "
                                f"{exc}") from None
        if spec.size not in SIZES or spec.colour not in COLOURS:
            raise InputError(w, f"unknown size or colour: {spec.size!r}, {spec.colour!r}")
        objects.append(spec)
    desc, owner, points, view = (arrays["desc"], arrays["owner"], arrays["points"],
                                 arrays["view"])
    n = len(desc)
    if desc.ndim != 2 or desc.shape[1] != DESCRIPTOR_SIZE:
        raise InputError(f"{where}: desc", f"expected shape (N, {DESCRIPTOR_SIZE}), got "
                                           f"{desc.shape}")
    if owner.shape != (n,) or view.shape != (n,):
        raise InputError(f"{where}: owner", f"expected shape ({n},), got {owner.shape}")
    if points.shape != (n, 3):
        raise InputError(f"{where}: points", f"expected shape ({n}, 3), got {points.shape}")
    if n and (owner.min() < 0 or owner.max() >= len(objects)):
        raise InputError(f"{where}: owner", f"expected indices 0..{len(objects) - 1}")
    return ModelDatabase(tuple(objects), desc.astype(np.float32), owner.astype(np.int64),
                         points.astype(float), view.astype(np.int64),
                         dict(meta.get("settings", {})))
