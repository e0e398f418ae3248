"""Progress bars: shown on a terminal, quiet when asked or when stderr is not a terminal."""

from __future__ import annotations

import io
import sys

from pbi.progress import progress_bar, tracked


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_bar_is_drawn_on_a_terminal_only(monkeypatch):
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    assert list(tracked(range(3), "bench x", unit="trial")) == [0, 1, 2]
    assert "bench x" in term.getvalue() and "3/3" in term.getvalue()
    with progress_bar(5, "collect", quiet=True) as bar:  # --json / --quiet
        bar.update(5)
    assert "collect" not in term.getvalue()
    pipe = io.StringIO()  # not a terminal: nothing
    monkeypatch.setattr(sys, "stderr", pipe)
    with progress_bar(5, "collect") as bar:
        bar.update(5)
    assert list(tracked([1, 2], "bench y")) == [1, 2]
    assert pipe.getvalue() == ""
