"""Files shipped inside the package, found through :mod:`importlib.resources`.

- ``rules/``: rule sets ("pbi-rules/1"), named by their file stem (``blocksworld``,
  ``blocksworld_hand``), with the experiences the learned one came from;
- ``scenarios/``: scene files (``paper_clearance``);
- ``ppddl/``: the PPDDL problems of ``pbi bench ippc``.

Because they are package data, an installed pbi (not only a checkout) finds them. Commands that
take a rule set or a scene accept a path or a packaged name: :func:`find_file` tries the path
first, then the name.
"""

from __future__ import annotations

import atexit
import contextlib
from importlib import resources
from pathlib import Path

from pbi.errors import InputError

#: the file kinds that commands accept by name: folder -> (suffixes, what one file is called)
KINDS: dict[str, tuple[tuple[str, ...], str]] = {
    "rules": ((".json",), "rule set"),
    "scenarios": ((".yaml", ".yml", ".toml"), "scenario"),
}

# as_file gives a real path for every resource; when the package is a plain folder (every pip
# install) that is the file itself, otherwise a temporary copy kept until the process ends
_OPENED = contextlib.ExitStack()
atexit.register(_OPENED.close)


def packaged_path(*parts: str) -> Path:
    """The path of a file or folder under ``pbi/data`` (``packaged_path("rules", "x.json")``)."""
    ref = resources.files(__name__)
    for part in parts:
        ref = ref / part
    return _OPENED.enter_context(resources.as_file(ref))


def _packaged(kind: str) -> dict[str, str]:
    """Packaged files of ``kind``: name (file stem) -> file name."""
    suffixes, _ = KINDS[kind]
    out = {}
    for ref in (resources.files(__name__) / kind).iterdir():
        name = ref.name
        if ref.is_file() and name.endswith(suffixes) and not name.endswith(".meta.json"):
            out[name.rsplit(".", 1)[0]] = name
    return dict(sorted(out.items()))


def packaged_names(kind: str) -> tuple[str, ...]:
    """The names (file stems) of the packaged files of ``kind`` ("rules" or "scenarios")."""
    return tuple(_packaged(kind))


def find_file(kind: str, text: str, where: str) -> Path:
    """``text`` as a path when such a file exists, else the packaged file of ``kind`` of that
    name (``blocksworld`` or ``blocksworld.json``); an error naming ``where`` and listing the
    packaged names when neither exists."""
    path = Path(text)
    if path.is_file():
        return path
    suffixes, what = KINDS[kind]
    files = _packaged(kind)
    stem = next((text[: -len(s)] for s in suffixes if text.endswith(s)), text)
    if stem in files and path.name == text:
        return packaged_path(kind, files[stem])
    raise InputError(where, f"{text!r} is neither a file nor the name of a packaged {what}; "
                            f"packaged {what}s: {', '.join(files)}")
