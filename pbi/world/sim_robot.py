"""SimRobot: the robot interface implemented on MuJoCo physics.

Hardware behaviour that the simulation reproduces (see :mod:`pbi.robot.interface`):

- **Arm.** Every 10 ms a position reference arrives. The on-board PID is modelled as a
  first-order smoothing of the reference, ``r <- q_ref + (r - q_ref) 2^(-dt/t_half)`` per physics
  step, followed by a stiff, critically damped joint servo (bandwidth ``servo_bandwidth_rad_s``,
  gains scaled by each joint's inertia). ``pid_half_decay_s`` is chosen so that the whole chain's
  step response halves its error in about 20 ms.
- **Hand.** Every ~100 ms a velocity reference arrives; each joint's velocity moves toward it with
  constant acceleration ``hand_acceleration_rad_s2`` and the integrated position is the
  reference of a compliant servo (bandwidth ``hand_servo_bandwidth_rad_s``: a finger pressed
  against an object builds its force gradually, as the SDH's fingers do). Like a
  current-limited motor, the reference never runs more than ``hand_max_lag_rad`` ahead of a
  blocked finger, and the torque is limited.
- **Pan-tilt unit.** The stereo rig's two axes (:class:`~pbi.robot.workcell.PanTiltUnit`) move
  every control period toward the commanded angles with a trapezoidal profile: the speed toward
  the target is min(v_max, v_stop(e)), reached with acceleration a, where v_stop is the highest
  speed from which whole periods of deceleration a stop on the remaining angle e (v_stop = a dt
  (sqrt(1/4 + 2 |e| / (a dt^2)) - 1/2), about sqrt(2 a |e|)); a command takes effect after the
  unit's command latency, a reading is its reading latency old, targets and readings are whole
  steps of the unit; the head (the mocap body carrying both eyes) follows the true angles. A
  stereo frame's calibration is computed from the reading when it is taken, as a driver computes
  it from the encoders (so a frame taken while the head moves is slightly off, as on hardware).
- **Sensors.** A tactile cell integrates over its sampling period: it reports the mean of the
  normal force over the physics steps of the last control period (a contact between two stiff
  bodies makes and breaks from one 2 ms physics step to the next; a real array's charge
  integration smooths that out). Joint and tactile readings with optional Gaussian noise and a
  latency of whole control periods; stereo frames at ``camera_rate_hz`` (a new frame at most
  that often).

Anything named ``debug_ground_truth_*`` reads the simulator's hidden state: for tests and
debugging only, never for the layers above the robot interface.
"""

from __future__ import annotations

import collections
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Never

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from pbi.robot.description import ARM_DOF, DOF, HOME_Q, SEGMENTS, TACTILE_EXPONENT, cell_area_m2
from pbi.robot.interface import (
    CONTROL_PERIOD_S,
    CommandError,
    JointState,
    PanTiltState,
    StereoCalibration,
    StereoFrame,
    TactileReading,
)
from pbi.world.camera import StereoRenderer
from pbi.world.model import Fixture, WorldModel
from pbi.world.scene import Scene

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SimConfig:
    """Parameters of the simulated hardware. Defaults reproduce the paper's robot."""

    pid_half_decay_s: float = 0.016
    servo_bandwidth_rad_s: float = 320.0
    hand_servo_bandwidth_rad_s: float = 40.0  # compliant fingers: pressure is controllable
    hand_acceleration_rad_s2: float = 6.0
    hand_max_velocity_rad_s: float = 1.2
    hand_max_lag_rad: float = 0.06
    camera_rate_hz: float = 3.0
    joint_noise_rad: float = 0.0
    tactile_noise_mpa: float = 0.0
    image_noise: float = 0.0  # standard deviation in grey levels (0..255)
    latency_periods: int = 0  # sensor latency in control periods (10 ms)
    settle_s: float = 0.3  # physics run before the robot starts, so objects come to rest
    initial_q: tuple[float, ...] = tuple(HOME_Q)
    initial_ptu: tuple[float, float] = (0.0, 0.0)  # (pan, tilt) rad, the rig's neutral view

    def __post_init__(self) -> None:
        if not 2.0 <= self.camera_rate_hz <= 4.0:
            raise ValueError("camera_rate_hz: expected 2..4 Hz (the paper's camera)")


@dataclass
class CommandStats:
    """Counts of commands received, clipped at a limit and refused, per command kind."""

    arm_commands: int = 0
    arm_clipped: int = 0
    hand_commands: int = 0
    hand_clipped: int = 0
    ptu_commands: int = 0
    ptu_clipped: int = 0
    refused: int = 0
    refusals: list[str] = field(default_factory=list)

    def as_dict(self) -> dict:
        return {"arm_commands": self.arm_commands, "arm_clipped": self.arm_clipped,
                "hand_commands": self.hand_commands, "hand_clipped": self.hand_clipped,
                "ptu_commands": self.ptu_commands, "ptu_clipped": self.ptu_clipped,
                "refused": self.refused}


class SimRobot:
    """The simulated robot, world and camera. Implements :class:`pbi.robot.interface.Robot`."""

    def __init__(self, scene: Scene | None, config: SimConfig | None = None, seed: int = 0,
                 fixtures: tuple[Fixture, ...] = ()) -> None:
        self.config = config or SimConfig()
        self.world = WorldModel(scene, fixtures=fixtures)
        self.model = self.world.model
        self.data = mujoco.MjData(self.model)
        self._rng = np.random.default_rng(seed)
        self.stats = CommandStats()
        self.limits = self.world.limits.copy()
        p = self.world.options.params
        self._cell_area = np.array([cell_area_m2(seg, p) for seg in SEGMENTS])[:, None, None]
        q0 = np.array(self.config.initial_q, float)
        if q0.shape != (DOF,):
            raise ValueError("initial_q: expected 14 joint angles")
        self.world.set_robot_q(self.data, q0)
        mujoco.mj_forward(self.model, self.data)
        self._set_servo_gains()
        self._index_actuators()
        self._arm_ref = q0[:7].copy()  # the last accepted arm reference
        self._arm_filtered = q0[:7].copy()  # the on-board smoothing's state
        self._hand_vref = np.zeros(7)  # the last accepted hand velocity reference
        self._hand_v = np.zeros(7)  # the ramped hand velocity
        self._hand_pos_ref = q0[7:].copy()
        self._apply_ctrl()
        self._substeps = int(round(CONTROL_PERIOD_S / self.model.opt.timestep))
        self._touch_mean = self.data.sensordata[self.world.tactile_adr].copy()
        self._history: collections.deque = collections.deque(
            maxlen=self.config.latency_periods + 1)
        self._renderer: StereoRenderer | None = None
        self._frame: StereoFrame | None = None
        self.ptu = self.world.ptu
        ptu0 = np.clip(np.array(self.config.initial_ptu, float), self.ptu.limits()[:, 0],
                       self.ptu.limits()[:, 1])
        self._ptu_angles = ptu0.copy()
        self._ptu_velocity = np.zeros(2)
        self._ptu_target = ptu0.copy()
        self._ptu_commands: collections.deque = collections.deque()  # (effective time, target)
        self._ptu_history: collections.deque = collections.deque(
            maxlen=int(round(self.ptu.reading_latency_s / CONTROL_PERIOD_S)) + 1)
        self.world.set_head(self.data, self._ptu_angles)
        mujoco.mj_forward(self.model, self.data)
        # called after every control period with this robot
        self.step_callbacks: list[Callable[[SimRobot], None]] = []
        n_settle = int(round(self.config.settle_s / CONTROL_PERIOD_S))
        for _ in range(n_settle):
            self._physics_period()
        self.data.time = 0.0
        self._history.clear()
        self._record_sensors()
        self._record_ptu()

    # ------------------------------------------------------------------ physics
    def _set_servo_gains(self) -> None:
        """Critically damped joint servos of a common bandwidth, gains scaled by inertia."""
        m, d = self.model, self.data
        M = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, M)
        for k, acts in enumerate(self.world.actuators):
            w = (self.config.servo_bandwidth_rad_s if k < ARM_DOF
                 else self.config.hand_servo_bandwidth_rad_s)
            for a, dof in zip(acts, self.world.joint_dof[k], strict=True):
                inertia = M[dof, dof]
                kp, kv = inertia * w * w, 2.0 * inertia * w
                m.actuator_gainprm[a, 0] = kp
                m.actuator_biasprm[a, :3] = (0.0, -kp, -kv)

    def _index_actuators(self) -> None:
        acts = self.world.actuators
        self._arm_act = np.array([acts[k][0] for k in range(7)])
        self._hand_act = np.array([a for k in range(7, 14) for a in acts[k]])
        self._hand_act_joint = np.array([k - 7 for k in range(7, 14) for _ in acts[k]])
        self._hand_qpos = np.array([self.world.joint_qpos[k][0] for k in range(7, 14)])

    def _apply_ctrl(self) -> None:
        ctrl = self.data.ctrl
        ctrl[self._arm_act] = self._arm_filtered
        ctrl[self._hand_act] = self._hand_pos_ref[self._hand_act_joint]

    def _physics_period(self) -> None:
        m, d = self.model, self.data
        dt = m.opt.timestep
        decay = 0.5 ** (dt / self.config.pid_half_decay_s)
        amax = self.config.hand_acceleration_rad_s2 * dt
        lo, hi = self.limits[7:, 0], self.limits[7:, 1]
        lag = self.config.hand_max_lag_rad
        touch = np.zeros(np.shape(self.world.tactile_adr))
        for _ in range(self._substeps):
            self._arm_filtered = self._arm_ref + (self._arm_filtered - self._arm_ref) * decay
            self._hand_v += np.clip(self._hand_vref - self._hand_v, -amax, amax)
            q_hand = d.qpos[self._hand_qpos]
            self._hand_pos_ref = np.clip(self._hand_pos_ref + self._hand_v * dt,
                                         np.maximum(lo, q_hand - lag),
                                         np.minimum(hi, q_hand + lag))
            self._apply_ctrl()
            mujoco.mj_step(m, d)
            touch += d.sensordata[self.world.tactile_adr]
        self._touch_mean = touch / self._substeps

    def _ptu_period(self) -> None:
        """One control period of the pan-tilt unit (module docstring)."""
        now = float(self.data.time)
        while self._ptu_commands and self._ptu_commands[0][0] <= now + 1e-9:
            self._ptu_target = self._ptu_commands.popleft()[1]
        if (not self._ptu_velocity.any()
                and np.array_equal(self._ptu_target, self._ptu_angles)):
            return  # at rest on its target: the period below would leave everything as it is
        dt, u = CONTROL_PERIOD_S, self.ptu
        err = self._ptu_target - self._ptu_angles
        dv = u.acceleration_rad_s2 * dt
        # the highest speed from which whole periods of deceleration stop on the target
        v_stop = dv * (np.sqrt(0.25 + 2.0 * np.abs(err) / (dv * dt)) - 0.5)
        v_want = np.sign(err) * np.minimum(u.max_speed_rad_s, v_stop)
        self._ptu_velocity += np.clip(v_want - self._ptu_velocity, -dv, dv)
        step = self._ptu_velocity * dt
        arrive = np.abs(step) >= np.abs(err)  # this period reaches the target: stop on it
        self._ptu_angles = np.where(arrive, self._ptu_target, self._ptu_angles + step)
        self._ptu_velocity = np.where(arrive, 0.0, self._ptu_velocity)
        self.world.set_head(self.data, self._ptu_angles)

    def _record_ptu(self) -> None:
        res = self.ptu.resolution_rad
        moving = bool(np.any(self._ptu_velocity != 0.0)
                      or np.any(self._ptu_target != self._ptu_angles) or self._ptu_commands)
        self._ptu_history.append((float(self.data.time), np.round(self._ptu_angles / res) * res,
                                  self._ptu_velocity.copy(), moving))

    def _record_sensors(self) -> None:
        d = self.data
        cells = self._touch_mean / self._cell_area / 1e6
        self._history.append((float(d.time), self.world.robot_q(d), self.world.robot_qdot(d),
                              cells))

    # ------------------------------------------------------------------ commands
    def _check(self, name: str, value: ArrayLike, shape: tuple[int, ...]) -> np.ndarray:
        arr = np.asarray(value, dtype=float)
        if arr.shape != shape:
            self._refuse(f"{name}: expected shape {shape}, got {arr.shape}")
        if not np.all(np.isfinite(arr)):
            self._refuse(f"{name}: contains NaN or infinite values")
        return arr

    def _refuse(self, message: str) -> Never:
        self.stats.refused += 1
        self.stats.refusals.append(message)
        log.warning("command refused, holding the last safe command: %s", message)
        raise CommandError(f"{message}; the robot holds its last safe command")

    def send_arm_positions(self, q_ref: ArrayLike) -> None:
        """Arm position reference (7,) rad; clipped to the joint limits."""
        q = self._check("send_arm_positions(q_ref)", q_ref, (7,))
        lo, hi = self.limits[:7, 0], self.limits[:7, 1]
        clipped = np.clip(q, lo, hi)
        self.stats.arm_commands += 1
        if np.any(clipped != q):
            self.stats.arm_clipped += 1
        self._arm_ref = clipped

    def send_hand_velocities(self, qdot_ref: ArrayLike) -> None:
        """Hand velocity reference (7,) rad/s; clipped to the maximum joint speed."""
        v = self._check("send_hand_velocities(qdot_ref)", qdot_ref, (7,))
        vmax = self.config.hand_max_velocity_rad_s
        clipped = np.clip(v, -vmax, vmax)
        self.stats.hand_commands += 1
        if np.any(clipped != v):
            self.stats.hand_clipped += 1
        self._hand_vref = clipped

    def send_ptu_positions(self, angles: ArrayLike) -> None:
        """Pan-tilt reference (2,) rad; clipped to the unit's limits, in effect after its
        command latency."""
        a = self._check("send_ptu_positions(angles)", angles, (2,))
        lim = self.ptu.limits()
        clipped = np.clip(a, lim[:, 0], lim[:, 1])
        self.stats.ptu_commands += 1
        if np.any(clipped != a):
            self.stats.ptu_clipped += 1
        res = self.ptu.resolution_rad  # a stepper stops on whole steps
        self._ptu_commands.append((self.time_s() + self.ptu.command_latency_s,
                                   np.round(clipped / res) * res))

    def step(self) -> None:
        """Advance one control period (10 ms) of simulated time."""
        self._ptu_period()
        self._physics_period()
        self._record_sensors()
        self._record_ptu()
        for cb in self.step_callbacks:
            cb(self)

    # ------------------------------------------------------------------ sensors
    def time_s(self) -> float:
        return float(self.data.time)

    @property
    def joint_limits(self) -> np.ndarray:
        return self.limits.copy()

    @property
    def ptu_limits(self) -> np.ndarray:
        return self.ptu.limits()

    def read_ptu(self) -> PanTiltState:
        t, angles, velocities, moving = self._ptu_history[0]
        return PanTiltState(t, angles.copy(), velocities.copy(), moving)

    @property
    def camera_period_s(self) -> float:
        return 1.0 / self.config.camera_rate_hz

    def read_joints(self) -> JointState:
        t, q, qd, _ = self._history[0]
        s = self.config.joint_noise_rad
        if s > 0:
            q = q + self._rng.normal(0.0, s, q.shape)
        return JointState(t, q.copy(), qd.copy())

    def read_tactile(self) -> TactileReading:
        t, _, _, cells = self._history[0]
        cells = cells.copy()
        s = self.config.tactile_noise_mpa
        if s > 0:
            cells = np.maximum(cells + self._rng.normal(0.0, s, cells.shape), 0.0)
        scalars = cells.sum(axis=(1, 2)) ** TACTILE_EXPONENT
        return TactileReading(t, cells, scalars)

    @property
    def calibration(self) -> StereoCalibration:
        """The stereo calibration at the head's true pose now (for rendering checks; a frame
        carries the calibration of the pan-tilt unit's reading)."""
        return self.ptu.calibration(self.world.rig, self._ptu_angles)

    def _render_pair(self) -> tuple[np.ndarray, np.ndarray]:
        if self._renderer is None:
            rig = self.world.rig
            self._renderer = StereoRenderer(self.model, rig.width, rig.height)
        return self._renderer.render_pair(self.data)

    def capture_stereo(self) -> StereoFrame:
        """The newest stereo frame; the camera delivers a new one every 1/camera_rate_hz s."""
        period = 1.0 / self.config.camera_rate_hz
        slot = math.floor(self.time_s() / period + 1e-9) * period
        if self._frame is None or self._frame.time_s < slot - 1e-9:
            left, right = self._render_pair()
            s = self.config.image_noise
            if s > 0:
                left = np.clip(left + self._rng.normal(0, s, left.shape), 0, 255).astype(np.uint8)
                right = np.clip(right + self._rng.normal(0, s, right.shape), 0,
                                255).astype(np.uint8)
            cal = self.ptu.calibration(self.world.rig, self.read_ptu().angles)
            self._frame = StereoFrame(self.time_s(), left, right, cal)
        return self._frame

    def render(self, camera: str = "overview") -> np.ndarray:
        """An image from any model camera (for videos and figures, not for perception)."""
        if self._renderer is None:
            rig = self.world.rig
            self._renderer = StereoRenderer(self.model, rig.width, rig.height)
        return self._renderer.render(self.data, camera)

    def command_report(self) -> dict:
        return self.stats.as_dict()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    # ------------------------------------------------------------------ debugging only
    def debug_ground_truth_poses(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Simulator ground truth: object id -> (position (3,), rotation matrix (3, 3)).

        For tests and debugging only; the layers above the robot interface use perception.
        """
        out = {}
        for oid, b in self.world.object_body.items():
            out[oid] = (self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy())
        return out


