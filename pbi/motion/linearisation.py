"""The tasks of a trajectory problem linearised at every slice of AICO's estimate, and the cost.

At slice t the tasks active there are linearised at the estimate's q0 = qhat_t. The
conditioned rows of all tasks stacked, J_q with errors e = y* - phi(q0) and precisions w (each
task's rho_t repeated over its rows), give the quadratic model of the state part of the task
cost at q = q0 + dq,

    sum_i rho_i |e_i - J_i dq|^2 = c_q - 2 g_q . dq + dq^T H_q dq,
    H_q = J_q^T W J_q,  g_q = J_q^T W e,  c_q = e^T W e,

and the velocity-conditioned rows J_v with targets y_v and precisions w_v that of the velocity
part, c_v - 2 g_v . qdot + qdot^T H_v qdot (H_v = J_v^T W_v J_v, g_v = J_v^T W_v y_v,
c_v = y_v^T W_v y_v). The task message is R = blockdiag(H_q, H_v), r = (g_q + H_q q0, g_v)
(:class:`Linearisation`). A slice's linearisation is reused while its joints moved less than
``relinearise_rad`` since (exact for linear task maps); the cost of a slice within that
distance is the quadratic model's first-order prediction.

Evaluating many slices (:meth:`TrajectoryLinearisation.linearise_many`), the tasks' values
and Jacobians are computed stacked where a task has a stacked form: joint-space tasks
(:class:`~pbi.control.tasks.base.JointSpaceTask`) at all the slices' q at once, an axis
alignment from the slices' axes and rotation Jacobians at once, and a collision task screened
over all slices by the pairs' distance lower bounds
(:meth:`~pbi.belief.distances.CollisionPairs.lower_bounds_many`, on the geoms' poses from one
pass of forward kinematics over the slices, :meth:`~pbi.belief.configuration.Configuration.
geom_poses_many`, where no other task needs the slice's configuration): a slice with no counted pair
bounded inside the margin has phi = 0, J = 0, the others are computed exactly. Slices with the
same tasks and precisions then get their linearisations stacked (one matrix product per block
for all of them).
"""

from __future__ import annotations

from typing import cast

import numpy as np

from pbi.belief.configuration import Configuration
from pbi.control.tasks.alignment import AxisAlignment
from pbi.control.tasks.base import JointSpaceTask
from pbi.control.tasks.collision import CollisionCost
from pbi.motion.trajectory_problem import Problem, ScheduledTask

#: (task index, phi (d,), J (d, n)) of one task at one slice
Item = tuple[int, np.ndarray, np.ndarray]
#: the items of tasks at slices, keyed (slice, task index)
Values = dict[tuple[int, int], Item]


class Linearisation:
    """The tasks active at a slice linearised at q0 (see the module docstring): ``q`` (n,),
    ``items`` [(k, phi, J)], the task message ``Ra`` = [R r] (2n, 2n+1) and the quadratic
    model's ``Hq``, ``gq``, ``cq``, ``Hv``, ``gv``, ``cv``.

    The figures are one row of arrays stacked over the slices linearised together
    (:meth:`arrays`); the attributes are views of that row, made when read."""

    __slots__ = ("_stack", "_i", "items")
    #: (qs, Ra, gq, cq, gv, cv) of the slices linearised together, and this slice's row
    _stack: tuple[np.ndarray, ...]
    _i: int
    items: list[Item]

    @property
    def q(self) -> np.ndarray:
        return self._stack[0][self._i]

    @property
    def Ra(self) -> np.ndarray:
        return self._stack[1][self._i]

    @property
    def R(self) -> np.ndarray:
        return self._stack[1][self._i, :, :-1]

    @property
    def r(self) -> np.ndarray:
        return self._stack[1][self._i, :, -1]

    @property
    def Hq(self) -> np.ndarray:
        n = self._stack[0].shape[1]
        return self._stack[1][self._i, :n, :n]

    @property
    def Hv(self) -> np.ndarray:
        n = self._stack[0].shape[1]
        return self._stack[1][self._i, n:, n:-1]

    @property
    def gq(self) -> np.ndarray:
        return self._stack[2][self._i]

    @property
    def cq(self) -> float:
        return float(self._stack[3][self._i])

    @property
    def gv(self) -> np.ndarray:
        return self._stack[4][self._i]

    @property
    def cv(self) -> float:
        return float(self._stack[5][self._i])

    @classmethod
    def at(cls, q: np.ndarray, items: list[Item], tasks: list[ScheduledTask], t: int
           ) -> Linearisation:
        """The linearisation of slice t at q (n,) from its items [(k, phi, J)]."""
        return cls.many(q[None, :], [items], tasks, [t])[0]

    @classmethod
    def many(cls, qs: np.ndarray, items: list[list[Item]], tasks: list[ScheduledTask],
             ts: list[int]) -> list[Linearisation]:
        """The linearisations of several slices ``ts`` at qs (S, n) with items [(k, phi, J)]
        each, whose tasks and precisions agree (the same k, rho and nu in the same order),
        computed stacked over the slices."""
        return cls.from_arrays(qs, items, *cls.arrays(qs, items, tasks, ts))

    @staticmethod
    def arrays(qs: np.ndarray, items: list[list[Item]], tasks: list[ScheduledTask],
               ts: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray,
                                       np.ndarray]:
        """What :meth:`many` computes, stacked: the task messages ``Ra`` (S, 2n, 2n+1) and
        ``gq``, ``cq``, ``gv``, ``cv`` (S, n), (S,), (S, n), (S,)."""
        S, n = qs.shape
        t0 = ts[0]
        Ra = np.zeros((S, 2 * n, 2 * n + 1))
        parts = {}
        for half, weight in (("q", "rho"), ("v", "nu")):
            Js, ys, ws = [], [], []
            for j, (k, _, J0) in enumerate(items[0]):
                st = tasks[k]
                w = getattr(st, weight)[t0]
                if w <= 0.0:
                    continue
                Js.append(np.array([it[j][2] for it in items]))
                if half == "q":
                    ys.append(st.task.target - np.array([it[j][1] for it in items]))
                else:
                    ys.append(np.broadcast_to(st.task.velocity_target, (S, J0.shape[0])))
                ws.append(np.full(J0.shape[0], w))
            if not Js:
                parts[half] = (np.zeros((S, n)), np.zeros(S))
                continue
            J, y, w = np.concatenate(Js, 1), np.concatenate(ys, 1), np.concatenate(ws)
            JtW = np.swapaxes(J, 1, 2) * w
            sl = slice(0, n) if half == "q" else slice(n, 2 * n)
            Ra[:, sl, sl] = JtW @ J
            g = np.einsum("sij,sj->si", JtW, y)
            parts[half] = (g, np.einsum("j,sj,sj->s", w, y, y))
        gq, cq = parts["q"]
        gv, cv = parts["v"]
        Ra[:, :n, -1] = gq + np.einsum("sij,sj->si", Ra[:, :n, :n], qs)
        Ra[:, n:, -1] = gv
        return Ra, gq, cq, gv, cv

    @classmethod
    def from_arrays(cls, qs: np.ndarray, items: list[list[Item]], Ra: np.ndarray,
                    gq: np.ndarray, cq: np.ndarray, gv: np.ndarray, cv: np.ndarray
                    ) -> list[Linearisation]:
        """One linearisation per slice from :meth:`arrays`' stacked figures (their rows; the
        q of each is copied)."""
        stack = (np.array(qs, float), Ra, gq, cq, gv, cv)
        out = []
        new = cls.__new__
        for i, it in enumerate(items):
            lin = new(cls)
            lin._stack, lin._i, lin.items = stack, i, it
            out.append(lin)
        return out

    def cost(self, x: np.ndarray) -> float:
        """The linearised task cost at x = (q, qdot) (2n,)."""
        n = self.q.shape[0]
        dq, qd = x[:n] - self.q, x[n:]
        return float(self.cq - 2.0 * self.gq @ dq + dq @ self.Hq @ dq
                     + self.cv - 2.0 * self.gv @ qd + qd @ self.Hv @ qd)


_JOINT, _AXIS, _SCREENED, _SINGLE = range(4)


def _kind_of(task: object) -> int:
    if isinstance(task, JointSpaceTask):
        return _JOINT
    if isinstance(task, AxisAlignment):
        return _AXIS
    if isinstance(task, CollisionCost):
        return _SCREENED
    return _SINGLE


class TrajectoryLinearisation:
    """Every slice's :class:`Linearisation` of a problem's tasks (``lin``, T+1, None until
    computed), on a configuration of its own, and the arrays they stack into."""

    def __init__(self, problem: Problem, relinearise_rad: float) -> None:
        self.problem = problem
        self.relinearise_rad = relinearise_rad
        self.configuration = Configuration(problem.model, problem.belief)
        T, tasks = problem.T, problem.tasks
        self.n = problem.phase.n
        self.lin: list[Linearisation | None] = [None] * (T + 1)
        self._stack: dict | None = None
        rho = np.array([st.rho for st in tasks]).reshape(len(tasks), T + 1).T
        nu = np.array([st.nu for st in tasks]).reshape(len(tasks), T + 1).T
        #: per task, how linearise_many evaluates it: stacked over the slices as a joint-space
        #: task or an axis alignment, screened as a collision task, or slice by slice (a
        #: scheduled task's class is the same at every slice)
        kind = self._kind = [_kind_of(st.task) for st in tasks]
        # the slices' precisions take few distinct values: each row computed once
        distinct, which = np.unique(np.concatenate([rho, nu], axis=1), axis=0,
                                    return_inverse=True)
        # per distinct row: its layout, its active tasks, whether it needs a configuration
        rows = []
        for row in distinct.tolist():
            r, v = row[:len(tasks)], row[len(tasks):]
            layout = tuple((k, r[k], v[k]) for k in range(len(tasks))
                           if r[k] > 0.0 or v[k] > 0.0)
            active = [k for k, _, _ in layout]
            rows.append((layout, active, any(kind[k] in (_AXIS, _SINGLE) for k in active)))
        per_slice = [rows[i] for i in np.ravel(which).tolist()]
        #: per slice, its tasks with their precisions (slices that agree are linearised
        #: together by linearise_many)
        self._layout = [row[0] for row in per_slice]
        #: per slice, the indices of the scheduled tasks active there (ScheduledTask.active)
        self.active = [row[1] for row in per_slice]
        #: per slice, whether a task there is computed on the slice's configuration (an axis
        #: alignment or a task without a stacked form)
        self._per_slice = [row[2] for row in per_slice]

    def linearise(self, xhat: np.ndarray, t: int) -> Linearisation:
        """Slice t's linearisation at xhat_t, reused while xhat_t moved less than
        ``relinearise_rad`` since."""
        q = xhat[t, :self.n]
        lin = self.lin[t]
        if lin is not None and np.abs(lin.q - q).max() <= self.relinearise_rad:
            return lin
        c, tasks = self.configuration, self.problem.tasks
        c.update(q)
        items = [(k, *tasks[k].task_at(t).compute(c)) for k in self.active[t]]
        lin = self.lin[t] = Linearisation.at(q, items, tasks, t)
        return lin

    def linearise_many(self, xhat: np.ndarray, ts: list[int]) -> None:
        """Linearise the slices ``ts`` at xhat, as :meth:`linearise` does one by one, the
        tasks' values computed stacked where they can be (see the module docstring)."""
        if not ts:
            return
        values = self._values(xhat, ts)
        tasks = self.problem.tasks
        groups: dict[tuple, list[int]] = {}
        for t in ts:
            groups.setdefault(self._layout[t], []).append(t)
        st = self._stacked_arrays()
        for group in groups.values():
            items = [[values[t, k] for k in self.active[t]] for t in group]
            qs = xhat[group, :self.n]
            Ra, gq, cq, gv, cv = Linearisation.arrays(qs, items, tasks, group)
            # the stacked rows at once, as _stacked would copy them one by one
            st["q"][group], st["Ra"][group], st["gq"][group] = qs, Ra, gq
            st["c"][group] = cq + cv
            held = st["lin"]
            for t, lin in zip(group, Linearisation.from_arrays(qs, items, Ra, gq, cq, gv, cv),
                              strict=True):
                self.lin[t] = held[t] = lin

    def _values(self, xhat: np.ndarray, ts: list[int]) -> Values:
        """The item (k, phi, J) of every active task k at every slice t in ``ts``, keyed (t, k)."""
        c, tasks, n = self.configuration, self.problem.tasks, self.n
        values: Values = {}
        joint: dict[int, list[int]] = {}
        axes: dict[int, list[tuple]] = {}
        screened: dict[int, list[tuple]] = {}
        kind = self._kind
        #: the geoms' poses of the slices a collision task screens, by slice
        poses: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        for t in ts:
            active = self.active[t]
            updated = self._per_slice[t]
            if updated:
                c.update(xhat[t, :n])
            frames: dict[str, tuple[np.ndarray, np.ndarray]] = {}  # UP1 and UP2 share theirs
            for k in active:
                how = kind[k]
                if how == _JOINT:
                    joint.setdefault(k, []).append(t)
                elif how == _AXIS:
                    task = cast(AxisAlignment, tasks[k].task)
                    frame = frames.get(task.frame)
                    if frame is None:
                        frame = frames[task.frame] = (c.frame_rotation(task.frame),
                                                      c.frame_rotation_jacobian(task.frame))
                    axes.setdefault(k, []).append((t, frame[0][:, task.axis], frame[1]))
                elif how == _SCREENED:
                    screened.setdefault(k, []).append(
                        (t, cast(CollisionCost, tasks[k].task_at(t)).pair_mask))
                    if updated and t not in poses:
                        poses[t] = c.geom_poses()
                else:
                    values[t, k] = (k, *tasks[k].task_at(t).compute(c))
        # grouped by the task's class above; only a collision task differs between slices
        for k, slices in joint.items():
            phi, J = cast(JointSpaceTask, tasks[k].task).compute_many(xhat[slices, :n])
            for i, t in enumerate(slices):
                values[t, k] = (k, phi[i], J[i])
        for k, entries in axes.items():
            phi, J = cast(AxisAlignment, tasks[k].task).compute_many(
                np.array([e[1] for e in entries]), np.array([e[2] for e in entries]))
            for i, (t, _, _) in enumerate(entries):
                values[t, k] = (k, phi[i], J[i])
        if screened:
            values.update(self._screened_all(xhat, screened, poses))
        return values

    def _screened_all(self, xhat: np.ndarray, screened: dict[int, list[tuple]],
                      poses: dict[int, tuple[np.ndarray, np.ndarray]]) -> Values:
        """The collision tasks k at their slices ``screened`` [k] [(t, pair mask)]
        (:meth:`_screened`), with the geoms' poses of the slices in ``poses``; the others'
        from one pass of forward kinematics."""
        tasks, values = self.problem.tasks, {}
        rest = sorted({t for entries in screened.values() for t, _ in entries} - set(poses))
        xpos_rest, xmat_rest = self.configuration.geom_poses_many(xhat[rest, :self.n])
        row = {t: i for i, t in enumerate(rest)}
        for k, entries in screened.items():
            if not poses:  # every slice's poses from the one pass
                at = [row[t] for t, _ in entries]
                same = at == list(range(len(rest)))
                xpos = xpos_rest if same else xpos_rest[at]
                xmat = xmat_rest if same else xmat_rest[at]
            else:
                xpos = np.array([poses[t][0] if t in poses else xpos_rest[row[t]]
                                 for t, _ in entries])
                xmat = np.array([poses[t][1] if t in poses else xmat_rest[row[t]]
                                 for t, _ in entries])
            values.update(self._screened(xhat, tasks[k], k, entries, xpos, xmat))
        return values

    def _screened(self, xhat: np.ndarray, st: ScheduledTask, k: int, entries: list[tuple],
                  xpos: np.ndarray, xmat: np.ndarray) -> Values:
        """A collision task at many slices [(t, pair mask)] whose geoms are at xpos (S, ngeom,
        3), xmat (S, ngeom, 9): the slices with a counted pair bounded inside the margin
        computed exactly, phi = 0 and J = 0 (what the task gives) at the others."""
        task = cast(CollisionCost, st.task)  # the caller's entries are a collision task's
        bounds = task.pairs.lower_bounds_many(xpos, xmat, task.margin_m)
        near = bounds < task.margin_m
        masks = [e[1] for e in entries]
        if all(m is not None for m in masks):
            near &= np.array(masks)
        elif any(m is not None for m in masks):
            near &= np.array([np.ones(len(task.pairs), bool) if m is None else m for m in masks])
        far = (k, np.zeros(1), np.zeros((1, self.n)))  # shared, read-only
        c = self.configuration
        out = {}
        rows_near = cast(np.ndarray, near.any(axis=1))  # (S,); numpy's stubs allow a scalar
        for (t, _), any_near in zip(entries, rows_near, strict=True):
            if any_near:
                c.update(xhat[t, :self.n])
                out[t, k] = (k, *st.task_at(t).compute(c))
            else:
                out[t, k] = far
        return out

    def stacked(self, xhat: np.ndarray) -> dict:
        """The linearisations of slices 1..T stacked (q, Hq, Hv, gq, gv, c = c_q + c_v, the
        task message [R r]), every slice that moved more than ``relinearise_rad`` since its
        linearisation (or has none) linearised again at xhat first."""
        T, n = self.problem.T, self.n
        st = self._stacked()
        far = np.abs(st["q"][1:] - xhat[1:, :n]).max(axis=1) > self.relinearise_rad
        moved = [t for t in range(1, T + 1) if self.lin[t] is None or far[t - 1]]
        if moved:
            self.linearise_many(xhat, moved)  # which refreshes their stacked rows
        return st

    def _stacked_arrays(self) -> dict:
        """The stacked arrays (allocated at the first call): row t holds the linearisation
        ``lin`` [t] (None, and q = inf, until it is computed); Hq, Hv and gv are views of the
        task messages Ra."""
        if self._stack is None:
            T, n = self.problem.T, self.n
            Ra = np.zeros((T + 1, 2 * n, 2 * n + 1))
            self._stack = {"lin": [None] * (T + 1), "q": np.full((T + 1, n), np.inf),
                           "Ra": Ra, "Hq": Ra[:, :n, :n], "Hv": Ra[:, n:, n:-1],
                           "gq": np.zeros((T + 1, n)), "gv": Ra[:, n:, -1],
                           "c": np.zeros(T + 1)}
        return self._stack

    def _stacked(self) -> dict:
        """The stacked arrays, rows 1..T refreshed where a slice's linearisation is another
        object than the one its row holds (after :meth:`pbi.motion.aico.AicoSolver.restore`)."""
        st = self._stacked_arrays()
        held = st["lin"]
        for t in range(1, self.problem.T + 1):
            lin = self.lin[t]
            if lin is not held[t] and lin is not None:
                held[t] = lin
                st["q"][t], st["gq"][t], st["c"][t] = lin.q, lin.gq, lin.cq + lin.cv
                st["Ra"][t] = lin.Ra
        return st

    def task_cost(self, xhat: np.ndarray) -> float:
        """sum over slices 1..T of sum_i rho_i |y*_i - phi_i|^2 + nu_i |ydot*_i - J_i qdot|^2
        at xhat (T+1, 2n), from the linearisations' quadratic models, evaluated stacked."""
        n = self.n
        st = self.stacked(xhat)
        dq = xhat[1:, :n] - st["q"][1:]
        qd = xhat[1:, n:]
        quadratic = (np.matmul(st["Hq"][1:], dq[:, :, None])[:, :, 0] * dq
                     + np.matmul(st["Hv"][1:], qd[:, :, None])[:, :, 0] * qd)
        return float(st["c"][1:].sum() - 2.0 * ((st["gq"][1:] * dq).sum()
                                                 + (st["gv"][1:] * qd).sum())
                     + quadratic.sum())

    def task_message(self, xhat: np.ndarray, t: int, which: str = "all"
                     ) -> tuple[np.ndarray, np.ndarray, float]:
        """(R_t, r_t, task cost at xhat_t) from slice t's linearisation. ``which``: "all"
        tasks, or "plan" (the non-live tasks only, for execution)."""
        lin = self.linearise(xhat, t)
        if which == "all":
            return lin.R.copy(), lin.r.copy(), lin.cost(xhat[t])
        tasks = self.problem.tasks
        planned = [(k, phi, J) for k, phi, J in lin.items if not tasks[k].live]
        if len(planned) == len(lin.items):
            return lin.R.copy(), lin.r.copy(), lin.cost(xhat[t])
        plan = Linearisation.at(lin.q, planned, tasks, t)
        return plan.R.copy(), plan.r.copy(), plan.cost(xhat[t])

    def planned_messages(self, xhat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(R, r) (T+1, 2n, 2n), (T+1, 2n) of the non-live tasks at every slice, linearised at
        xhat: :meth:`task_message` (t, "plan") for all slices, the slices with the same tasks
        and precisions stacked."""
        T, n, tasks = self.problem.T, self.n, self.problem.tasks
        Ra = np.zeros((T + 1, 2 * n, 2 * n + 1))
        self.linearise_many(xhat, self._stale_slices(xhat))
        lins = self._every_slice()
        # slices with the same tasks and precisions have the same planned ones
        by_layout: dict[tuple, list[int]] = {}
        for t in range(T + 1):
            by_layout.setdefault(self._layout[t], []).append(t)
        for layout, group in by_layout.items():
            keep = [j for j, (k, _, _) in enumerate(layout) if not tasks[k].live]
            if not keep:
                continue
            planned = [[lins[t].items[j] for j in keep] for t in group]
            qs = np.array([lins[t].q for t in group])
            Ra[group] = Linearisation.arrays(qs, planned, tasks, group)[0]
        return Ra[:, :, :-1], Ra[:, :, -1]  # views of the one array

    def _stale_slices(self, xhat: np.ndarray) -> list[int]:
        """The slices 0..T that have no linearisation or moved more than ``relinearise_rad``
        since."""
        T, n = self.problem.T, self.n
        q = self._stacked()["q"].copy()  # rows 1..T: those of ``lin``
        lin0 = self.lin[0]
        q[0] = np.inf if lin0 is None else lin0.q
        moved = (np.abs(q - xhat[:, :n]).max(axis=1) > self.relinearise_rad).tolist()
        return [t for t in range(T + 1) if moved[t] or self.lin[t] is None]

    def _every_slice(self) -> list[Linearisation]:
        """``lin`` once every slice is linearised."""
        out = [lin for lin in self.lin if lin is not None]
        if len(out) != len(self.lin):
            raise RuntimeError("a slice without a linearisation")  # linearise_many did them all
        return out
