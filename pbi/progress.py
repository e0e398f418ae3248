"""Progress bars of the long commands (collection, learning, simulated campaigns, benchmarks),
with tqdm, on stderr.

A bar is shown only where someone watches: never with ``quiet`` (the commands' ``--json`` or
``--quiet``), and not when stderr is not a terminal (tqdm's ``disable=None``), so logs and
pipes get no carriage-return noise. Output that is not progress goes through the bar's
``write`` (printed above the bar, or plainly when it is hidden).
"""

from __future__ import annotations

import sys
from collections.abc import Iterable

from tqdm import tqdm


def progress_bar(total: int | None, desc: str, quiet: bool = False, unit: str = "it",
                 initial: int = 0) -> tqdm:
    """A bar counting to ``total`` (None: a counter without an end)."""
    return tqdm(total=total, desc=desc, unit=unit, initial=initial, file=sys.stderr,
                disable=True if quiet else None, dynamic_ncols=True, leave=True)


def tracked(items: Iterable, desc: str, quiet: bool = False, total: int | None = None,
            unit: str = "it") -> Iterable:
    """``items`` with a bar advancing once per item."""
    if total is None and hasattr(items, "__len__"):
        total = len(items)  # type: ignore[arg-type]  # it has __len__
    return tqdm(items, total=total, desc=desc, unit=unit, file=sys.stderr,
                disable=True if quiet else None, dynamic_ncols=True, leave=True)
