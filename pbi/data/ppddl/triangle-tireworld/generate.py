"""Write the triangle tire world problems p01-p10 beside this file (sizes 3, 5, ..., 21).

The roads of a problem of size n = 2k + 1 form a triangle of locations l-i-j (row i, column
j, i + j <= n + 1): the bottom row runs straight from l-1-1 (start) to l-1-n (goal) and has no
spare tyres; each row above is joined to the one below by one-way roads up (l-i-j to
l-(i+1)-j) and back down diagonally (l-(i+1)-j to l-i-(j+1)), from every column of an odd row
and from the odd columns of an even row; the odd rows above the bottom run straight too. Every
location above the bottom row that a road reaches holds a spare. Along the edge of the
triangle every stop has a spare, so a car that changes its tyre wherever it gets a flat always
arrives: the optimal probability of reaching the goal is 1. The short way along the bottom row
has no spares and arrives with probability 2^-(n-1).

Run: python pbi/data/ppddl/triangle-tireworld/generate.py
"""

from __future__ import annotations

from pathlib import Path

HERE = Path(__file__).resolve().parent

Location = tuple[int, int]


def locations(n: int) -> list[Location]:
    """The locations of a triangle of size ``n``, row by row."""
    return [(i, j) for i in range(1, n + 1) for j in range(1, n + 2 - i)]


def roads(n: int) -> list[tuple[Location, Location]]:
    """The one-way roads of a triangle of size ``n``."""
    out = [((1, j), (1, j + 1)) for j in range(1, n)]
    for i in range(1, n):
        for j in range(1, n + 1 - i):  # the columns of row i + 1
            if i % 2 == 1 or j % 2 == 1:
                out.append(((i, j), (i + 1, j)))
                out.append(((i + 1, j), (i, j + 1)))
    for i in range(3, n + 1, 2):
        out.extend(((i, j), (i, j + 1)) for j in range(1, n + 1 - i))
    return out


def spares(n: int) -> list[Location]:
    """The locations with a spare tyre: every one above the bottom row that a road reaches."""
    reached = {b for _, b in roads(n)}
    return sorted(loc for loc in reached if loc[0] > 1)


def name(loc: Location) -> str:
    return f"l-{loc[0]}-{loc[1]}"


def problem(k: int) -> str:
    """The text of problem p``k`` (size 2k + 1)."""
    n = 2 * k + 1
    objs = " ".join(name(x) for x in locations(n))
    init = ["(vehicle-at l-1-1)", "(not-flattire)"]
    init += [f"(road {name(a)} {name(b)})" for a, b in roads(n)]
    init += [f"(spare-in {name(x)})" for x in spares(n)]
    body = "\n         ".join(init)
    return (f"; Triangle tire world of size {n} (written by generate.py)\n"
            f"(define (problem triangle-tire-p{k:02d})\n"
            f"  (:domain triangle-tire)\n"
            f"  (:objects {objs} - location)\n"
            f"  (:init {body})\n"
            f"  (:goal (vehicle-at l-1-{n}))\n"
            f"  (:goal-reward 100)\n"
            f"  (:metric maximize (reward)))\n")


if __name__ == "__main__":
    for k in range(1, 11):
        (HERE / f"p{k:02d}.pddl").write_text(problem(k))
