"""Relational beliefs: marginals of on, upright and inhand from uncertain object poses.

:func:`belief_state` turns the robot's object tracks (a pose with covariance and a presence
probability per known object, or none; :mod:`pbi.perception.memory`) and its tactile evidence
into a relational state with the formats.md ``beliefs``/``presence`` extension. It is the
probabilistic version of :mod:`pbi.symbols.abstraction` (the same thresholds,
:class:`~pbi.symbols.abstraction.AbstractionParameters`).

**upright(a).** The axis's tilt vector (two components across the vertical) is Gaussian around
the estimate's tilt t with standard deviation sigma per component, so its length is Rice
distributed: P(upright) = P(|tilt| < theta_u) = F_ncx2((theta_u / sigma)^2; 2, (t / sigma)^2).

**What a rests on.** An object that is not held rests on exactly one thing. The options and
their prior weights are the table (1), each other located object b (its presence p_b), and a
support the camera did not see: a known object c that is not located (``unseen`` or ``lost``)
standing on the table under a (``hidden_known_prior``), two such objects c on d
(``hidden_known_prior``^2), or an object the robot does not know (``unknown_prior``); and the
same hidden supports standing on a located object b below a (one known c, or an unknown one):
the middle of a pile whose top and bottom were seen. With the gap g between a's bottom and the
option's top (bottom/top as in the abstraction) and s^2 = var(bottom_a) + var(top_b) + tau^2
(tau = ``on_gap_m`` / 2 the contact tolerance), the likelihoods are N(g; 0, s^2) times, for an
object b, the probability p_xy(b) that the centres' x/y offset d ~ N(mu, sigma_xy^2 I) lies
within the ``on_xy_factor`` (r_a + r_b) disc (again a Rice CDF); a hidden known support of
height h gives N(bottom_a; h, s^2) on the table and N(bottom_a; top_b + h, s^2) on b, and an
unknown support is uniform over the heights a pile can have (above b: the rest of them). A
hidden support on b carries b's presence and p_xy(b); one on the table is possible only where
no located object below a stands in the way, so its weight is scaled by 1 - max_b p_b p_xy(b).
P(on(a, o)) is the normalised product of prior and likelihood, times a's own presence. A known
object claimed as a hidden support has its prior lowered by the probability of the claim for
the next floating object (one object cannot stand under two).

A hidden support gets the literals its option implies: on(a, c), on(c, t) (on(c, b) on b) and
upright(c) (or on(c, d), on(d, t), upright of both); an unknown one is a hypothesised object
``h1``, ``h2``, … with presence equal to its probability, block(h), on(a, h), on(h, t) (on(h,
b)) and upright(h) at that probability, and no size or colour (formats.md: unknown function
values may be omitted).

**inhand(x)** for the object the hand holds (the internal model's belief): 1 when at least
``inhand_min_segments`` tactile scalars exceed ``inhand_pressure``, half that when only some
do, 0 when none does (it slipped).

Known objects without a pose are listed with ``block`` and their values, and with nothing else
unless a hidden-support hypothesis claims them: their support is unknown. Objects in ``gone``
(lost and not found anywhere) are ``out``. Marginals within ``certain`` of 1 are written as
facts, within ``certain`` of 0 left out (closed world), the rest as ``beliefs``.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy.stats import ncx2, norm

from pbi.robot.description import TABLE
from pbi.robot.objects import axis_tilt
from pbi.robot.workcell import MAX_PILE_HEIGHT_M
from pbi.symbols.abstraction import AbstractionParameters

LOCATED = ("seen", "remembered", "held", "placed")


@dataclass(frozen=True)
class BeliefParameters:
    certain: float = 0.02
    hidden_known_prior: float = 0.01
    unknown_prior: float = 0.002
    #: the lowest support a hidden object can give (m): the smallest object's height less
    #: the contact tolerance
    min_hidden_support_m: float = 0.06
    abstraction: AbstractionParameters = field(default_factory=AbstractionParameters)


@dataclass(frozen=True)
class Hypothesis:
    """A support the camera did not see under ``above``: ``objects`` bottom to top (known
    ids, or one hypothesised id), their believed centres ``positions`` (k, 3),
    ``probability``, and what the lowest of them stands on (``base``: the table, or a located
    object)."""

    above: str
    objects: tuple[str, ...]
    positions: np.ndarray
    probability: float
    known: bool
    base: str = TABLE


@dataclass(frozen=True)
class RelationalBelief:
    """The belief as formats.md JSON (``json``), the hidden-support ``hypotheses``, and the
    objects whose support is unknown (``unsupported``: the known objects without a pose, not
    held and not gone, and the hypothesised ones)."""

    json: dict
    hypotheses: tuple[Hypothesis, ...]
    unsupported: tuple[str, ...]

    def marginal(self, literal: str) -> float:
        if literal in self.json["facts"]:
            return 1.0
        return float(self.json.get("beliefs", {}).get(literal, 0.0))

    def map_json(self) -> dict:
        """The most probable state: facts and the beliefs of at least 1/2, hypothesised objects
        of presence at least 1/2 (without beliefs or presence)."""
        return map_state(self.json)


def map_state(obj: Mapping) -> dict:
    """The most probable relational state of a state with beliefs (formats.md): the literals
    of probability at least 1/2 become facts, hypothesised objects of presence below 1/2 and
    every literal naming them are dropped."""
    presence = obj.get("presence", {})
    drop = {o for o, p in presence.items() if p < 0.5}
    facts = set(obj["facts"]) | {k for k, p in obj.get("beliefs", {}).items() if p >= 0.5}

    def names_dropped(lit: str) -> bool:
        args = lit[lit.index("(") + 1:-1].split(",")
        return any(a.strip() in drop for a in args)

    return {"objects": [o for o in obj["objects"] if o not in drop],
            "facts": sorted(f for f in facts if not names_dropped(f)),
            "values": {k: v for k, v in obj.get("values", {}).items() if not names_dropped(k)}}


def _rice_cdf(radius: float, offset: float, sigma: float) -> float:
    """P(|x| < radius) for x ~ N(mu, sigma^2 I_2) with |mu| = offset."""
    if sigma <= 1e-9:
        return float(offset < radius)
    return float(ncx2.cdf((radius / sigma) ** 2, 2, (offset / sigma) ** 2))


def _half_extent(height: float, radius: float, axis: ArrayLike) -> float:
    tilt = axis_tilt(np.asarray(axis, float))
    return height / 2 * math.cos(tilt) + radius * math.sin(tilt)


# C901 kept, docs/architecture.md (Code checks): one pass over the objects with shared tallies
def belief_state(specs: Sequence, tracks: Mapping, held: str | None = None,  # noqa: C901
                 tactile_scalars: np.ndarray | None = None, gone: Iterable[str] = (),
                 params: BeliefParameters | None = None) -> RelationalBelief:
    """The relational belief (module docstring). ``specs``: the known objects (id, radius_m,
    height_m, size_id, colour_id); ``tracks``: id -> track (status, position, position_cov,
    axis, tilt_std_rad, presence); ``held``: the object the internal model holds, with the
    tactile scalars (6,) as evidence; ``gone``: lost objects not found anywhere."""
    p = params or BeliefParameters()
    ab = p.abstraction
    spec = {s.id: s for s in specs}
    gone = set(gone)
    located = {o: t for o, t in tracks.items()
               if o in spec and t.status in LOCATED and o != held and t.position is not None}
    hidden_pool = [o for o in spec if o not in located and o != held and o not in gone]
    marg: dict[str, float] = {f"table({TABLE})": 1.0}
    values: dict[str, int] = {}
    for s in specs:
        marg[f"block({s.id})"] = 1.0
        values[f"size({s.id})"] = int(s.size_id)
        values[f"colour({s.id})"] = int(s.colour_id)
    for o in gone:
        marg[f"out({o})"] = 1.0

    def add(lit: str, prob: float) -> None:
        marg[lit] = min(1.0, marg.get(lit, 0.0) + prob)

    if held is not None:
        pressed = 0 if tactile_scalars is None else int(
            np.sum(np.asarray(tactile_scalars, float) > ab.inhand_pressure))
        add(f"inhand({held})", min(pressed / ab.inhand_min_segments, 1.0) if pressed else 0.0)
        if held in tracks and tracks[held].axis is not None:
            t = tracks[held]
            add(f"upright({held})", _rice_cdf(ab.upright_tilt_rad, axis_tilt(t.axis),
                                                max(t.tilt_std_rad, 1e-6)))

    tau2 = (ab.on_gap_m / 2) ** 2
    claimed: dict[str, float] = {}
    hypotheses: list[Hypothesis] = []
    n_unknown = 0
    # lower objects first, so that a pile's hidden bottom is claimed by the object just above
    order = sorted(located, key=lambda o: float(located[o].position[2]))
    for a in order:
        ta, sa = located[a], spec[a]
        add(f"upright({a})", ta.presence * _rice_cdf(
            ab.upright_tilt_rad, axis_tilt(ta.axis), max(ta.tilt_std_rad, 1e-6)))
        bottom = float(ta.position[2]) - _half_extent(sa.height_m, sa.radius_m, ta.axis)
        var_a = float(ta.position_cov[2, 2])
        options: list[tuple[str, float, tuple]] = []
        s2 = var_a + tau2
        options.append((TABLE, norm.pdf(bottom - ab.table_z_m, scale=math.sqrt(s2)), ()))
        hidden = bottom > p.min_hidden_support_m
        xy = np.asarray(ta.position[:2], float)
        unknown_lik = 1.0 / (MAX_PILE_HEIGHT_M - p.min_hidden_support_m)
        blocked = 0.0  # the most probable located object below a, under it
        on_located: list[tuple[str, float, tuple]] = []
        for b, tb in located.items():
            if b == a:
                continue
            sb = spec[b]
            top = float(tb.position[2]) + _half_extent(sb.height_m, sb.radius_m, tb.axis)
            s2b = var_a + float(tb.position_cov[2, 2]) + tau2
            d = np.asarray(ta.position[:2]) - np.asarray(tb.position[:2])
            sxy = math.sqrt((np.trace(ta.position_cov[:2, :2])
                             + np.trace(tb.position_cov[:2, :2])) / 2)
            pxy = _rice_cdf(ab.on_xy_factor * (sa.radius_m + sb.radius_m),
                            float(np.linalg.norm(d)), sxy)
            options.append((b, tb.presence * pxy * norm.pdf(bottom - top,
                                                            scale=math.sqrt(s2b)), ()))
            gap = bottom - top
            if not hidden or gap <= p.min_hidden_support_m or tb.presence * pxy <= 1e-6:
                continue
            blocked = max(blocked, tb.presence * pxy)
            for c in hidden_pool:  # a pile's middle the camera did not see
                hc = spec[c].height_m
                prior = p.hidden_known_prior * (1.0 - claimed.get(c, 0.0))
                on_located.append((c, tb.presence * pxy * prior
                                   * norm.pdf(gap - hc, scale=math.sqrt(s2b)),
                                   ((c,), np.array([[*xy, top + hc / 2]]), b)))
            room = MAX_PILE_HEIGHT_M - top - p.min_hidden_support_m
            if room > 0:
                on_located.append(("?", tb.presence * pxy * p.unknown_prior / room,
                                   (("?",), np.array([[*xy, (top + bottom) / 2]]), b)))
        if hidden:
            free = 1.0 - blocked  # a hidden support on the table stands where nothing is
            for c in hidden_pool:
                hc = spec[c].height_m
                prior = free * p.hidden_known_prior * (1.0 - claimed.get(c, 0.0))
                options.append((c, prior * norm.pdf(bottom - hc, scale=math.sqrt(s2)),
                                ((c,), np.array([[*xy, hc / 2]]), TABLE)))
                for d_ in hidden_pool:
                    if d_ == c:
                        continue
                    hd = spec[d_].height_m
                    prior2 = prior * p.hidden_known_prior * (1.0 - claimed.get(d_, 0.0))
                    options.append((c, prior2 * norm.pdf(bottom - hc - hd,
                                                         scale=math.sqrt(s2)),
                                    ((d_, c), np.array([[*xy, hd / 2], [*xy, hd + hc / 2]]),
                                     TABLE)))
            options.append(("?", free * p.unknown_prior * unknown_lik,
                            (("?",), np.array([[*xy, bottom / 2]]), TABLE)))
            options.extend(on_located)
        total = sum(w for _, w, _ in options)
        if total <= 0:
            continue
        for target, w, hyp in options:
            prob = ta.presence * w / total
            if prob <= 1e-6:
                continue
            if not hyp:
                add(f"on({a},{target})", prob)
                continue
            objs, pos, base = hyp
            if objs == ("?",):
                if prob <= p.certain:
                    continue
                n_unknown += 1
                h = _fresh_id(spec, n_unknown)
                objs = (h,)
                add(f"block({h})", prob)
                marg[f"presence:{h}"] = prob
            add(f"on({a},{objs[-1]})", prob)
            below = base
            for o in objs:
                add(f"on({o},{below})", prob)
                add(f"upright({o})", prob)
                below = o
                if o in spec:
                    claimed[o] = min(1.0, claimed.get(o, 0.0) + prob)
            if prob > p.certain:
                hypotheses.append(Hypothesis(a, objs, pos, prob, objs[0] in spec, base))
    return _assemble(specs, marg, values, hypotheses, located, held, gone, p)


def _fresh_id(spec: Mapping, k: int) -> str:
    n = k
    while f"h{n}" in spec:
        n += 1
    return f"h{n}"


def _assemble(specs: Sequence, marg: dict, values: dict, hypotheses: list, located: Mapping,
              held: str | None, gone: set[str], p: BeliefParameters) -> RelationalBelief:
    presence = {k.split(":", 1)[1]: v for k, v in marg.items() if k.startswith("presence:")}
    hyp_ids = sorted(presence, key=lambda h: int(h[1:]))
    facts, beliefs = [], {}
    for lit, prob in marg.items():
        if lit.startswith("presence:"):
            continue
        if prob >= 1.0 - p.certain:
            facts.append(lit)
        elif prob > p.certain:
            beliefs[lit] = round(float(prob), 4)
    obj: dict = {"objects": [TABLE, *(s.id for s in specs), *hyp_ids],
                 "facts": sorted(facts), "values": dict(sorted(values.items()))}
    if beliefs:
        obj["beliefs"] = dict(sorted(beliefs.items()))
    pres = {h: round(float(v), 4) for h, v in presence.items() if v < 1.0 - p.certain}
    if pres:
        obj["presence"] = pres
    unsupported = tuple(s.id for s in specs if s.id not in located and s.id != held
                        and s.id not in gone) + tuple(hyp_ids)
    return RelationalBelief(obj, tuple(hypotheses), unsupported)
