"""Experiences: transitions (s, a, s') stored as JSON Lines, one transition a line.

``{"state": STATE, "action": "grab(a)", "next": STATE}`` (docs/formats.md, "Experiences"); the
action is a ground atom over the state's objects. Files may be large, so reading is streaming and
errors name ``file:line`` and the field.
"""

from __future__ import annotations

import json
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from pbi.errors import InputError
from pbi.symbols.literal import Atom, is_variable, parse_atom
from pbi.symbols.state import DERIVED_FUNCTIONS, DERIVED_PREDICATES, State, write_atomically


@dataclass(frozen=True)
class Experience:
    """One transition: in ``state`` the ``action`` was applied and ``next`` was observed."""

    state: State
    action: Atom
    next: State

    def to_json(self) -> dict:
        return {"state": self.state.to_json(), "action": str(self.action),
                "next": self.next.to_json()}

    @classmethod
    def from_json(cls, obj: object, where: str = "") -> Experience:
        pre = f"{where}: " if where else ""
        if not isinstance(obj, dict):
            raise InputError(where, "expected an object with state, action and next")
        unknown = sorted(set(obj) - {"state", "action", "next"})
        if unknown:
            raise InputError(where, f"unknown field(s) {unknown}; expected state, action, next")
        for key in ("state", "action", "next"):
            if key not in obj:
                raise InputError(where, f"missing field {key!r}")
        state = State.from_json(obj["state"], f"{pre}state")
        action = parse_atom(obj["action"], f"{pre}action")
        if action.name in DERIVED_PREDICATES or action.name in DERIVED_FUNCTIONS:
            raise InputError(f"{pre}action", f"{action.name} is a derived symbol, not an action")
        objs = set(state.objects)
        for a in action.args:
            if is_variable(a):
                raise InputError(f"{pre}action", f"the action must be ground; {a} is a variable")
            if a not in objs:
                raise InputError(f"{pre}action", f"{action} names {a!r}, which is not an object "
                                                 "of the state")
        nxt = State.from_json(obj["next"], f"{pre}next")
        return cls(state, action, nxt)


def read_experiences(path: str | os.PathLike) -> Iterator[Experience]:
    """Stream the experiences of a JSON Lines file; blank lines are skipped."""
    p = Path(path)
    try:
        f = p.open()
    except OSError as exc:
        raise InputError(str(p), f"cannot read: {exc.strerror}") from exc
    with f:
        for lineno, line in enumerate(f, start=1):
            if not line.strip():
                continue
            where = f"{p}:{lineno}"
            try:
                obj = json.loads(line)
            except json.JSONDecodeError as exc:
                raise InputError(where, f"not valid JSON (column {exc.colno}): {exc.msg}") from exc
            yield Experience.from_json(obj, where)


def _line(exp: Experience) -> str:
    return json.dumps(exp.to_json()) + "\n"


def write_experiences(exps: Iterable[Experience], path: str | os.PathLike) -> None:
    """Write experiences as JSON Lines, atomically."""
    write_atomically(path, "".join(_line(e) for e in exps))


def append_experience(exp: Experience, path: str | os.PathLike) -> None:
    """Append one experience as one line and flush it to disk."""
    with open(path, "a") as f:
        f.write(_line(exp))
        f.flush()
        os.fsync(f.fileno())
