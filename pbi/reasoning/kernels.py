"""Compiled loops (numba) over the ground rules of a model without derived literals: which
rules hold in an exact state, h_add of exact states, and the atoms of a state that can no
longer matter.

Literal space of these kernels: 0..L−1 for "atom i holds", L..2L−1 for "atom i does not hold".
Rules are given as compressed index lists (``ptr`` arrays of length R + 1).

h_add (:mod:`pbi.reasoning.heuristic` states the definition) is computed by Gauss-Seidel
sweeps of c(ℓ) ← min(c(ℓ), 1 + Σ_{x ∈ ctx(r)} c(x)) over the rules r achieving ℓ, from
c = 0 for the literals that hold and the cap D for the others, until a sweep changes
nothing. The fixpoint is the same as that of the synchronous sweeps (the least solution below
the cap); updating in place only reaches it in fewer sweeps.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def rules_holding(state: np.ndarray, pos_ptr: np.ndarray, pos_idx: np.ndarray,
                  neg_ptr: np.ndarray, neg_idx: np.ndarray) -> np.ndarray:
    """Indices of the rules whose context holds in ``state`` (0/1 per atom)."""
    R = pos_ptr.shape[0] - 1
    out = np.empty(R, dtype=np.int64)
    n = 0
    for r in range(R):
        ok = True
        for k in range(pos_ptr[r], pos_ptr[r + 1]):
            if state[pos_idx[k]] == 0:
                ok = False
                break
        if ok:
            for k in range(neg_ptr[r], neg_ptr[r + 1]):
                if state[neg_idx[k]] != 0:
                    ok = False
                    break
        if ok:
            out[n] = r
            n += 1
    return out[:n]


@njit(cache=True)
def hadd_states(states: np.ndarray, ctx_ptr: np.ndarray, ctx_idx: np.ndarray,
                ach_ptr: np.ndarray, ach_idx: np.ndarray, cube_ptr: np.ndarray,
                cube_idx: np.ndarray, cap: float) -> np.ndarray:
    """h_add (capped at ``cap``) of each row of ``states`` (N, L) to the goal given as cubes
    of literals (the least over the cubes of their summed literal costs)."""
    N, L = states.shape
    R = ctx_ptr.shape[0] - 1
    C = cube_ptr.shape[0] - 1
    out = np.empty(N)
    cost = np.empty(2 * L)
    for s in range(N):
        for i in range(L):
            if states[s, i] != 0:
                cost[i] = 0.0
                cost[L + i] = cap
            else:
                cost[i] = cap
                cost[L + i] = 0.0
        changed = True
        while changed:
            changed = False
            for r in range(R):
                c = 1.0
                for k in range(ctx_ptr[r], ctx_ptr[r + 1]):
                    c += cost[ctx_idx[k]]
                    if c >= cap:
                        break
                if c >= cap:
                    continue
                for k in range(ach_ptr[r], ach_ptr[r + 1]):
                    lit = ach_idx[k]
                    if c < cost[lit]:
                        cost[lit] = c
                        changed = True
        best = cap
        for q in range(C):
            total = 0.0
            for k in range(cube_ptr[q], cube_ptr[q + 1]):
                total += cost[cube_idx[k]]
            if total < best:
                best = total
        out[s] = best
    return out


# C901 kept, docs/architecture.md (Code checks): a compiled fixpoint loop nest
@njit(cache=True)
def irrelevant_atoms(state: np.ndarray, ctx_ptr: np.ndarray, ctx_idx: np.ndarray,  # noqa: C901
                     ach_ptr: np.ndarray, ach_idx: np.ndarray,
                     goal_atom: np.ndarray) -> np.ndarray:
    """The atoms (0/1 per atom) that no longer matter in ``state`` (module docstring)."""
    L = state.shape[0]
    R = ctx_ptr.shape[0] - 1
    reach = np.zeros(2 * L, dtype=np.uint8)
    for i in range(L):
        if state[i] != 0:
            reach[i] = 1
        else:
            reach[L + i] = 1
    fired = np.zeros(R, dtype=np.uint8)
    changed = True
    while changed:
        changed = False
        for r in range(R):
            if fired[r]:
                continue
            ok = True
            for k in range(ctx_ptr[r], ctx_ptr[r + 1]):
                if reach[ctx_idx[k]] == 0:
                    ok = False
                    break
            if ok:
                fired[r] = 1
                for k in range(ach_ptr[r], ach_ptr[r + 1]):
                    if reach[ach_idx[k]] == 0:
                        reach[ach_idx[k]] = 1
                        changed = True
    # the relevant atoms: the goal's, those of every context that can hold, and for every
    # rule that cannot fire but mentions an atom not yet relevant, one frozen literal's atom
    relevant = np.zeros(L, dtype=np.uint8)
    for i in range(L):
        if goal_atom[i]:
            relevant[i] = 1
    for r in range(R):
        if fired[r]:
            for k in range(ctx_ptr[r], ctx_ptr[r + 1]):
                lit = ctx_idx[k]
                relevant[lit if lit < L else lit - L] = 1
    changed = True
    while changed:
        changed = False
        for r in range(R):
            if fired[r]:
                continue
            mentions_other = False
            blocked = False
            first = -1
            for k in range(ctx_ptr[r], ctx_ptr[r + 1]):
                lit = ctx_idx[k]
                atom = lit if lit < L else lit - L
                if relevant[atom] == 0:
                    mentions_other = True
                if reach[lit] == 0:
                    if first < 0:
                        first = atom
                    if relevant[atom]:
                        blocked = True
            if mentions_other and not blocked:
                relevant[first] = 1
                changed = True
    irrelevant = np.empty(L, dtype=np.uint8)
    for i in range(L):
        irrelevant[i] = 1 - relevant[i]
    return irrelevant


@njit(cache=True)
def irrelevant_atoms_many(states: np.ndarray, ctx_ptr: np.ndarray, ctx_idx: np.ndarray,
                          ach_ptr: np.ndarray, ach_idx: np.ndarray,
                          goal_atom: np.ndarray) -> np.ndarray:
    """:func:`irrelevant_atoms` of each row of ``states`` (N, L)."""
    out = np.empty(states.shape, dtype=np.uint8)
    for s in range(states.shape[0]):
        out[s] = irrelevant_atoms(states[s], ctx_ptr, ctx_idx, ach_ptr, ach_idx, goal_atom)
    return out


def compressed(lists: list[list[int]]) -> tuple[np.ndarray, np.ndarray]:
    """(ptr, idx) of a list of index lists."""
    ptr = np.zeros(len(lists) + 1, dtype=np.int64)
    for k, x in enumerate(lists):
        ptr[k + 1] = ptr[k] + len(x)
    idx = np.array([i for x in lists for i in x], dtype=np.int64)
    return ptr, idx
