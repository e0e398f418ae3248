"""Tokens to s-expressions: the first stage of the PPDDL reader.

A token is ``(``, ``)`` or a maximal run of other non-blank characters; ``;`` starts a comment
that runs to the end of the line. Symbols are folded to lower case (PDDL names are
case-insensitive). Every symbol and list remembers the line it started on, so that later
stages can name the file and line of what they reject.
"""

from __future__ import annotations

import re

from pbi.errors import InputError


class Sym(str):
    """A symbol with the line it was read on."""

    line: int

    def __new__(cls, text: str, line: int) -> Sym:
        s = super().__new__(cls, text)
        s.line = line
        return s


class SList(list):
    """A parenthesised list with the line of its opening parenthesis."""

    def __init__(self, items: list, line: int) -> None:
        super().__init__(items)
        self.line = line


_TOKEN = re.compile(r"\(|\)|[^\s()]+")


def parse_sexprs(text: str, name: str = "") -> list[SList]:
    """All top-level s-expressions of ``text`` (a file may hold several definitions); errors
    name ``name`` and the line."""
    stack: list[SList] = []
    forms: list[SList] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split(";", 1)[0]
        for m in _TOKEN.finditer(line):
            tok = m.group(0)
            if tok == "(":
                stack.append(SList([], lineno))
            elif tok == ")":
                if not stack:
                    raise InputError(f"{name}:{lineno}", "unbalanced ')': expected '(' first")
                done = stack.pop()
                if stack:
                    stack[-1].append(done)
                else:
                    forms.append(done)
            else:
                if not stack:
                    raise InputError(f"{name}:{lineno}",
                                     f"unexpected symbol {tok!r}: expected '(define ...'")
                stack[-1].append(Sym(tok.lower(), lineno))
    if stack:
        raise InputError(f"{name}:{stack[-1].line}",
                         "'(' opened here is never closed: expected ')'")
    if not forms:
        raise InputError(f"{name}:1", "empty file: expected '(define ...)'")
    return forms


def parse_sexpr(text: str, name: str = "") -> SList:
    """The one s-expression of ``text``; errors name ``name`` and the line."""
    forms = parse_sexprs(text, name)
    if len(forms) > 1:
        raise InputError(f"{name}:{forms[1].line}", "unexpected text '(' after the closing "
                         "parenthesis of the first expression")
    return forms[0]


def line_of(x: object, default: int = 0) -> int:
    """The line a symbol or list was read on (``default`` for anything else)."""
    return getattr(x, "line", default)
