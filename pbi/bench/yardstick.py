"""A fixed reference workload that tells how fast the machine is while a benchmark runs.

pbi's timings are bound by many small calls (MuJoCo kinematics, NumPy on 14-vectors and 28 x 28
matrices, Python loops), and a virtual machine's speed at such work changes from hour to hour
by factors of two or three with nothing else running. ``pbi bench NAME`` times this workload
just before and just after the benchmark (``machine.yardstick_ms``), so that a figure can be
read against the speed of the machine at those moments (the start and the end of the run: a
slow spell can also begin and end inside a run).

The workload is pbi's kind of work but none of pbi's code: a 7-joint arm defined here, forward
kinematics and a site Jacobian, a damped least-squares step solved by a 28 x 28 Cholesky, and a
Python loop over the joints. It stays the same as pbi changes, so yardsticks of any two
commits compare. ``checksum`` is the result of the computation, the same on every run.
"""

from __future__ import annotations

import math
import statistics
import time
from dataclasses import dataclass

import mujoco
import numpy as np

#: a 7-joint arm of capsules, fixed: the yardstick must not change when pbi's models do
_ARM_XML = """
<mujoco>
  <worldbody>
    <body name="l0"><joint type="hinge" axis="0 0 1"/><geom type="capsule" size="0.04 0.1"/>
    <body name="l1" pos="0 0 0.2"><joint type="hinge" axis="0 1 0"/>
      <geom type="capsule" size="0.04 0.1"/>
    <body name="l2" pos="0 0 0.2"><joint type="hinge" axis="0 0 1"/>
      <geom type="capsule" size="0.035 0.1"/>
    <body name="l3" pos="0 0 0.2"><joint type="hinge" axis="0 1 0"/>
      <geom type="capsule" size="0.035 0.1"/>
    <body name="l4" pos="0 0 0.2"><joint type="hinge" axis="0 0 1"/>
      <geom type="capsule" size="0.03 0.08"/>
    <body name="l5" pos="0 0 0.16"><joint type="hinge" axis="0 1 0"/>
      <geom type="capsule" size="0.03 0.05"/>
    <body name="l6" pos="0 0 0.1"><joint type="hinge" axis="0 0 1"/>
      <geom type="capsule" size="0.03 0.03"/><site name="tip" pos="0 0 0.06"/>
    </body></body></body></body></body></body></body>
  </worldbody>
</mujoco>
"""

#: steps per timed repetition (6-25 ms on the AMD EPYC of 2026-12-24)
STEPS = 300


@dataclass(frozen=True)
class Yardstick:
    """The workload's median time per repetition (ms), its repetitions, and its result."""

    ms: float
    repeats: int
    checksum: float


def _workload(model: mujoco.MjModel, data: mujoco.MjData, steps: int) -> float:
    """``steps`` damped least-squares steps of the arm's tip toward a target; returns the sum
    of the final joint angles (the same on every run)."""
    n = model.nv
    jacp = np.zeros((3, n))
    q = np.zeros(n)
    target = np.array([0.3, 0.2, 0.6])
    S = np.eye(2 * n) * 1e-2
    for _ in range(steps):
        data.qpos[:] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, None, 0)
        e = target - data.site_xpos[0]
        M = S.copy()
        M[:n, :n] += jacp.T @ jacp
        b = np.zeros(2 * n)
        b[:n] = jacp.T @ e
        L = np.linalg.cholesky(M)
        dq = np.linalg.solve(L.T, np.linalg.solve(L, b))[:n]
        s = 0.0
        for j in range(n):  # a Python loop of the kind a task's bookkeeping makes
            s += math.sin(q[j]) * dq[j]
        q = q + 0.5 * dq + 1e-9 * s
    return float(q.sum())


def measure(repeats: int = 9) -> Yardstick:
    """Time the workload ``repeats`` times (after one untimed run); the median in ms."""
    model = mujoco.MjModel.from_xml_string(_ARM_XML)
    data = mujoco.MjData(model)
    checksum = _workload(model, data, STEPS)
    times = []
    for _ in range(max(repeats, 1)):
        t0 = time.perf_counter()
        _workload(model, data, STEPS)
        times.append((time.perf_counter() - t0) * 1e3)
    return Yardstick(round(statistics.median(times), 3), len(times), checksum)
