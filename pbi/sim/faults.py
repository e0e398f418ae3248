"""Faults the real world does to a robot's belief, injected into the simulated world.

For benchmarks (``pbi bench agent --faults``): one fault per run, of the kind and at the action
chosen by :func:`plan_fault` from the run's seed. Everything here acts on the simulator (the
world), never on the agent's software: the agent meets the fault only through its sensors.

- ``push``: after the state was perceived and before action k, a pile (the objects stacked at
  one place) is pushed 2–4 cm in a random direction.
- ``topple``: before action k, a pile of two or more objects topples: its upper objects come
  to stand on the table beside it (upright: this fault tests the belief; a slip tests what
  the hand does with an object on its side).
- ``slip``: during the first puton at or after action k, after a random 0.5–2.5 s of its
  motion (counted from the action's first arm command: a look before the place does not move
  the arm), the fingers' friction drops to ``slip_friction`` for 0.4 s: the object slips out
  of the hand wherever it is.
- ``missed_detection``: in the frames taken during action k (the observation that ends it,
  and a look before a place), one object (chosen at random) is not in the images (not
  detected).
- ``camera_noise``: from action k on, Gaussian noise of ``noise_grey`` grey levels in every
  image.
- ``late_control``: during action k, every arm command arrives 1–3 control periods late with
  probability ``late_probability`` (the robot holds its previous reference meanwhile).
"""

from __future__ import annotations

import collections
import logging
import math
from collections.abc import Collection
from dataclasses import dataclass
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from pbi.robot.interface import CONTROL_PERIOD_S
from pbi.robot.workcell import MIN_PILE_GAP_M, in_pile_region
from pbi.sim.executor import SimExecutor
from pbi.symbols.literal import Atom
from pbi.symbols.state import State
from pbi.world.scene import Scene
from pbi.world.sim_robot import SimConfig, SimRobot

log = logging.getLogger(__name__)

FAULT_KINDS = ("push", "topple", "slip", "missed_detection", "camera_noise", "late_control")


@dataclass(frozen=True)
class FaultPlan:
    """One fault: its ``kind``, the action index ``step`` at which it happens, and the seed of
    its random choices."""

    kind: str
    step: int
    seed: int
    slip_friction: float = 0.02
    noise_grey: float = 6.0
    late_probability: float = 0.3

    def to_json(self) -> dict:
        return {"kind": self.kind, "step": self.step, "seed": self.seed}


def plan_fault(index: int, seed: int) -> FaultPlan:
    """The fault of run ``index``: the kinds in turn (:data:`FAULT_KINDS`), at action 0 or 1."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, index, 7]))
    return FaultPlan(FAULT_KINDS[index % len(FAULT_KINDS)], int(rng.integers(0, 2)),
                     int(rng.integers(2**31)))


class FaultySimRobot(SimRobot):
    """The simulated robot with hooks a fault uses: hidden objects in frames, image noise,
    late arm commands."""

    def __init__(self, scene: Scene | None, config: SimConfig | None = None, seed: int = 0) -> None:
        super().__init__(scene, config, seed)
        self.hide_objects: set[str] = set()  # not drawn in frames while set
        self.noise_grey = 0.0
        self.late_probability = 0.0
        self.arm_commands = 0  # arm commands received (a slip's clock starts at one)
        self._late_rng = np.random.default_rng(seed + 1)
        self._late: collections.deque = collections.deque()  # (due time, q_ref)

    def _render_pair(self) -> tuple[np.ndarray, np.ndarray]:
        if not self.hide_objects:
            left, right = super()._render_pair()
        else:
            m = self.model
            mats = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_MATERIAL, f"mat_{o}")
                    for o in self.hide_objects]
            saved = m.mat_rgba[mats].copy()
            m.mat_rgba[mats, 3] = 0.0
            try:
                left, right = super()._render_pair()
            finally:
                m.mat_rgba[mats] = saved
        if self.noise_grey > 0:
            left, right = (np.clip(img + self._rng.normal(0, self.noise_grey, img.shape), 0,
                                   255).astype(np.uint8) for img in (left, right))
        return left, right

    def send_arm_positions(self, q_ref: ArrayLike) -> None:
        self.arm_commands += 1
        if self.late_probability > 0 and self._late_rng.random() < self.late_probability:
            delay = int(self._late_rng.integers(1, 4))
            self._late.append((self.time_s() + delay * 0.01 - 1e-9, np.array(q_ref, float)))
            return
        super().send_arm_positions(q_ref)

    def step(self) -> None:
        while self._late and self._late[0][0] <= self.time_s():
            super().send_arm_positions(self._late.popleft()[1])
        super().step()

    # ------------------------------------------------------------------ the world
    def piles(self) -> list[list[str]]:
        """The objects stacked at each place (true poses), bottom to top."""
        truth = self.debug_ground_truth_poses()
        specs = {o.id: o for o in self.world.require_scene().objects}
        left = sorted(specs, key=lambda o: truth[o][0][2])
        piles: list[list[str]] = []
        for o in left:
            for p in piles:
                b = p[0]
                if np.linalg.norm(truth[o][0][:2] - truth[b][0][:2]) < (
                        specs[o].radius_m + specs[b].radius_m):
                    p.append(o)
                    break
            else:
                piles.append([o])
        return piles

    def move_object(self, object_id: str, pos: ArrayLike, yaw: float | None = None) -> None:
        """Put an object at ``pos`` (its centre), at rest (upright when ``yaw`` is given)."""
        adr = self.world.object_qpos[object_id]
        self.data.qpos[adr:adr + 3] = pos
        if yaw is not None:
            self.data.qpos[adr + 3:adr + 7] = (math.cos(yaw / 2), 0, 0, math.sin(yaw / 2))
        jid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_JOINT, f"obj_{object_id}_free")
        dof = int(self.model.jnt_dofadr[jid])
        self.data.qvel[dof:dof + 6] = 0.0
        mujoco.mj_forward(self.model, self.data)

    def lay_down(self, object_id: str, xy: ArrayLike, yaw: float) -> None:
        """Put a cylinder at rest on its side on the table at ``xy``, its axis at ``yaw``."""
        spec = {o.id: o for o in self.world.require_scene().objects}[object_id]
        side = np.array([math.cos(math.pi / 4), 0.0, math.sin(math.pi / 4), 0.0])  # z -> x
        turn = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
        quat = np.zeros(4)
        mujoco.mju_mulQuat(quat, turn, side)
        adr = self.world.object_qpos[object_id]
        self.data.qpos[adr + 3:adr + 7] = quat
        x, y = np.asarray(xy, float)[:2]
        self.move_object(object_id, (float(x), float(y), spec.radius_m + 0.001))

    def free_spot(self, radius: float, near: ArrayLike, rng: np.random.Generator,
                  exclude: Collection[str] = frozenset()) -> np.ndarray | None:
        """A table place for an object of ``radius`` within 0.25 m of ``near``, clear of every
        other object by the scene format's gap."""
        truth = self.debug_ground_truth_poses()
        specs = {o.id: o for o in self.world.require_scene().objects}
        for _ in range(300):
            xy = np.asarray(near, float)[:2] + rng.uniform(-0.25, 0.25, 2)
            if not in_pile_region(xy):
                continue
            if all(np.linalg.norm(xy - truth[o][0][:2]) >= radius + specs[o].radius_m
                   + MIN_PILE_GAP_M / 2 for o in specs if o not in exclude):
                return xy
        return None


class FaultyExecutor(SimExecutor):
    """:class:`~pbi.sim.executor.SimExecutor` on a :class:`FaultySimRobot` that injects one
    fault (module docstring); ``applied`` says whether and how it happened."""

    def __init__(self, plan: FaultPlan, **kwargs: Any) -> None:
        super().__init__(make_robot=FaultySimRobot, **kwargs)
        self.plan = plan
        self.rng = np.random.default_rng(plan.seed)
        self.actions = 0
        self.applied: dict = {}
        self._pending_hide = False
        self._slip_armed = False

    def reset(self, scene: Scene) -> State:
        self.actions = 0
        self.applied = {}
        return super().reset(scene)

    @property
    def sim(self) -> FaultySimRobot:
        assert isinstance(self.robot, FaultySimRobot)
        return self.robot

    def act(self, action: Atom) -> State:
        k = self.actions
        self.actions += 1
        kind = self.plan.kind
        if k == self.plan.step and not self.applied:
            if kind == "push":
                self._push()
            elif kind == "topple":
                self._topple()
            elif kind == "slip":
                self._slip_armed = True
            elif kind == "camera_noise":
                self.sim.noise_grey = self.plan.noise_grey
                self.applied = {"noise_grey": self.plan.noise_grey, "at_action": k}
            elif kind == "late_control":
                self.sim.late_probability = self.plan.late_probability
                self.applied = {"late_probability": self.plan.late_probability,
                                "at_action": k}
            elif kind == "missed_detection":
                self._pending_hide = True
        callback = None
        if self._slip_armed and action.name == "puton" and not self.applied:
            callback = self._slip_callback(k)
            self.sim.step_callbacks.append(callback)
        try:
            if self._pending_hide:
                return self._act_then_hide(action, k)
            return super().act(action)
        finally:
            if callback is not None:
                self.sim.step_callbacks.remove(callback)
                callback.restore()
            if kind == "late_control" and k == self.plan.step:
                self.sim.late_probability = 0.0

    def _act_then_hide(self, action: Atom, k: int) -> State:
        """Act, one object hidden in every frame taken during the action."""
        self._pending_hide = False
        oid = str(self.rng.choice([o.id for o in self.sim.world.require_scene().objects]))
        self.applied = {"hidden": oid, "at_action": k}
        self.sim.hide_objects = {oid}
        try:
            return super().act(action)
        finally:
            self.sim.hide_objects = set()

    def _settle(self, seconds: float = 0.3) -> None:
        for _ in range(int(round(seconds / 0.01))):
            self.sim.step()

    def _push(self) -> None:
        sim = self.sim
        held = self.belief.held_object
        piles = [p for p in sim.piles() if held not in p]
        if not piles:
            return
        pile = piles[int(self.rng.integers(len(piles)))]
        truth = sim.debug_ground_truth_poses()
        dist = float(self.rng.uniform(0.02, 0.04))
        for _ in range(20):
            ang = float(self.rng.uniform(0, 2 * math.pi))
            d = dist * np.array([math.cos(ang), math.sin(ang), 0.0])
            if in_pile_region(truth[pile[0]][0][:2] + d[:2]):
                break
        for o in pile:
            sim.move_object(o, truth[o][0] + d + (0, 0, 0.001))
        self._settle()
        self.applied = {"pile": pile, "moved_m": round(dist, 4),
                        "direction_rad": round(ang, 3)}

    def _topple(self) -> None:
        sim = self.sim
        held = self.belief.held_object
        piles = [p for p in sim.piles() if held not in p and len(p) >= 2]
        if not piles:
            self.applied = {"none": "no pile of two or more objects"}
            return
        pile = piles[int(self.rng.integers(len(piles)))]
        specs = {o.id: o for o in sim.world.require_scene().objects}
        truth = sim.debug_ground_truth_poses()
        moved = []
        for o in pile[1:]:
            xy = sim.free_spot(specs[o].radius_m, truth[pile[0]][0], self.rng, exclude={o})
            if xy is None:
                continue
            sim.move_object(o, (xy[0], xy[1], specs[o].height_m / 2 + 0.001),
                            float(self.rng.uniform(-math.pi, math.pi)))
            moved.append(o)
        self._settle()
        self.applied = {"pile": pile, "toppled": moved}

    def _slip_callback(self, k: int) -> _Slip:
        sim = self.sim
        fingers = [g for g in range(sim.model.ngeom) if sim.model.geom_priority[g] == 1]
        return _Slip(self, k, float(self.rng.uniform(0.5, 2.5)), fingers)


class _Slip:
    """A step callback: the fingers' friction drops for 0.4 s, ``delay`` s after the first
    arm command it sees."""

    def __init__(self, owner: FaultyExecutor, k: int, delay: float, fingers: list[int]) -> None:
        self.owner, self.k, self.delay, self.fingers = owner, k, delay, fingers
        self.saved = owner.sim.model.geom_friction[fingers].copy()
        self.commands = owner.sim.arm_commands
        self.start = math.inf
        self.on = self.done = False

    def __call__(self, robot: SimRobot) -> None:
        t = robot.time_s()
        if self.start == math.inf and self.owner.sim.arm_commands > self.commands:
            self.start = t - CONTROL_PERIOD_S + self.delay  # the command began the last step
        if not self.on and not self.done and t >= self.start:
            robot.model.geom_friction[self.fingers] = self.saved * self.owner.plan.slip_friction
            self.on = True
            self.owner.applied = {"at_action": self.k, "slip_at_s": round(t, 2)}
        elif self.on and t >= self.start + 0.4:
            self.restore()

    def restore(self) -> None:
        if self.on:
            self.owner.sim.model.geom_friction[self.fingers] = self.saved
            self.on, self.done = False, True
