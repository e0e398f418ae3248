"""The ground model as a Markov decision process over exact states: the applicable actions of
a state and their successor distributions, enumerated fast and remembered.

For PPDDL models (``exclusive``, no derived literals, one group per ground rule) the rules
whose context holds in a state are found by one compiled loop over all rules
(:func:`pbi.reasoning.kernels.rules_holding`); each holding rule is the one rule of its action
that applies (the cases of an action exclude each other). Its outcomes give
s' = (s ∖ del_o) ∪ add_o. Other models (NID rules with derived literals and deictic
references) use :meth:`GroundModel.applicable` and :meth:`GroundModel.outcomes`. Both count
the noise outcome as no change, and both give the same distributions.

:class:`Abstraction` maps a state of such a model to the key that clears the atoms which can
no longer matter for a goal (:func:`pbi.reasoning.kernels.irrelevant_atoms`): states with the
same key have the same successor distributions on the key's atoms and the same goal test, so
planners and value iteration may treat them as one state.
"""

from __future__ import annotations

import numpy as np

from pbi.reasoning.ground import GroundModel
from pbi.reasoning.kernels import compressed, irrelevant_atoms_many, rules_holding

Successors = tuple[tuple[int, tuple[tuple[float, int], ...]], ...]  # (action, ((p, s'), …))
MEMO_SIZE = 400_000


def state_vectors(bits: list[int], n_atoms: int) -> np.ndarray:
    """Exact states as 0/1 rows (N, L)."""
    nbytes = max(1, (n_atoms + 7) // 8)
    raw = np.frombuffer(b"".join(int(x).to_bytes(nbytes, "little") for x in bits),
                        dtype=np.uint8).reshape(len(bits), nbytes)
    return np.unpackbits(raw, axis=1, bitorder="little")[:, :n_atoms]


class Transitions:
    """Successor distributions of a ground model's states (see the module docstring)."""

    def __init__(self, model: GroundModel) -> None:
        self.model = model
        self._memo: dict[int, Successors] = {}
        self.fast = model.exclusive and not model.derived and all(
            r.group == k for k, r in enumerate(model.rules))
        if self.fast:
            self._contexts = (*compressed([list(r.pos) for r in model.rules]),
                              *compressed([list(r.neg) for r in model.rules]))
            self.outcome_masks = [
                tuple((o.p, sum(1 << i for i in o.add), sum(1 << i for i in o.delete))
                      for o in r.outcomes) for r in model.rules]

    def successors(self, bits: int) -> Successors:
        """The applicable actions of state ``bits`` with their successor distributions."""
        hit = self._memo.get(bits)
        if hit is not None:
            return hit
        out = self._fast(bits) if self.fast else self._slow(bits)
        if len(self._memo) >= MEMO_SIZE:
            self._memo.clear()
        self._memo[bits] = out
        return out

    def _fast(self, bits: int) -> Successors:
        x = state_vectors([bits], self.model.n_atoms)[0]
        holds = rules_holding(x, *self._contexts)
        out = []
        for r in holds:
            dist: dict[int, float] = {}
            for p, add, dele in self.outcome_masks[r]:
                s2 = (bits & ~dele) | add
                dist[s2] = dist.get(s2, 0.0) + p
            out.append((self.model.rules[r].action,
                        tuple((p, s2) for s2, p in dist.items() if p > 0)))
        out.sort()
        return tuple(out)

    def _slow(self, bits: int) -> Successors:
        m = self.model
        return tuple((a, tuple(m.outcomes(bits, a))) for a in m.applicable(bits))


class Abstraction:
    """Keys of states with the atoms that no longer matter cleared (see the module docstring);
    the identity for models with derived literals. ``goal_atoms``: the atoms the goal tests."""

    def __init__(self, model: GroundModel, goal_atoms: set[int]) -> None:
        self.model = model
        self._memo: dict[int, int] = {}
        self.active = not model.derived
        if self.active:
            La = model.n_atoms
            ctx = [list(r.pos) + [La + i for i in r.neg] for r in model.rules]
            ach = [sorted({i for o in r.outcomes for i in o.add}
                          | {La + i for o in r.outcomes for i in o.delete}) for r in model.rules]
            goal = np.zeros(La, dtype=np.uint8)
            goal[sorted(goal_atoms)] = 1
            self._arrays = (*compressed(ctx), *compressed(ach), goal)

    def key(self, bits: int) -> int:
        """The state with its irrelevant atoms cleared."""
        return self.keys([bits])[0]

    def keys(self, states: list[int]) -> list[int]:
        """:meth:`key` of many states (computed together)."""
        if not self.active:
            return list(states)
        new = [s for s in dict.fromkeys(states) if s not in self._memo]
        if new:
            if len(self._memo) + len(new) > MEMO_SIZE:
                self._memo.clear()
            masks = irrelevant_atoms_many(state_vectors(new, self.model.n_atoms),
                                          *self._arrays)
            packed = np.packbits(masks, axis=1, bitorder="little")
            for s, row in zip(new, packed, strict=True):
                self._memo[s] = s & ~int.from_bytes(row.tobytes(), "little")
        return [self._memo[s] for s in states]
