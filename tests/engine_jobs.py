"""Jobs for the engine's tests: light to import, since every spawned worker imports them."""

from __future__ import annotations

import os
import signal
import time
from pathlib import Path


def square_late(i: int) -> dict:
    """A JSON-able result; early indices finish last."""
    time.sleep(0.05 * (5 - i % 5))
    return {"i": i, "square": i * i}


def fail_on_three(i: int) -> int:
    if i == 3:
        raise ValueError("three is bad")
    return i


def record_and_stall(folder: str, stall: int, i: int) -> int:
    """Records each attempt (a file per index and pid); job ``stall`` announces its pid in
    ``stall.pid`` on its first attempt and waits to be killed."""
    d = Path(folder)
    (d / f"attempt_{i}_{os.getpid()}").touch()
    if i == stall and not (d / "stall.pid").exists():
        (d / "stall.pid.tmp").write_text(str(os.getpid()))
        os.replace(d / "stall.pid.tmp", d / "stall.pid")
        time.sleep(120)  # the test kills this process long before
    return 10 * i


def die_on_one(i: int) -> int:
    if i == 1:
        os.kill(os.getpid(), signal.SIGKILL)
    return i
