"""The episode engine: a function of an index, mapped over numbered jobs in parallel.

Collection (:mod:`pbi.sim.collect`) runs its episodes through it, and any other job made of
independent numbered runs can too (scenes of an agent benchmark, say): the job is a picklable
function ``fn(i) -> result`` (a module-level function, or a :func:`functools.partial` of one)
whose result is JSON-able, and :func:`map_indexed` yields ``(i, fn(i))`` **in the order of the
indices**, whatever the order in which they complete. So a deterministic ``fn`` gives the same
stream, and a collection the same file, for any worker count and either engine.

Engines (:class:`EngineSpec`):

- ``pool`` (default): ``workers`` local processes (``spawn`` context, so each builds its own
  MuJoCo and EGL state); with one worker the jobs run in the calling process. The parent hands
  each worker one index at a time over its own pipe, so it knows which index every worker runs:
  a worker that dies (killed, out of memory, a crash in native code) loses only that index,
  which is run again in a fresh worker, at most ``max_retries`` times. An exception raised by
  ``fn`` is not retried (it would be raised again): it ends the map with an error naming the
  index and the worker's traceback.
- ``ray``: each index is a Ray task (``ray`` is an optional extra, imported only here). With no
  ``address`` a new local Ray with ``workers`` CPUs is started for the map and stopped after it
  (even where a cluster of ``ray start`` runs; Ray's raylet must register within 30 s of its
  start, so a machine too loaded for that cannot start it);
  with ``address`` (``ray://host:10001``, ``host:6379`` or ``auto``) the map joins that cluster
  and keeps ``workers`` tasks in flight. Ray reruns a task whose worker died
  (``max_retries``); an exception raised by ``fn`` ends the map as above. Every node of a
  cluster needs pbi installed at the same version (the tasks import it); the driver's
  ``MUJOCO_GL`` and ``PYOPENGL_PLATFORM`` are passed to the workers (``RENDER_ENV``).

Results are held until every earlier index has been yielded; at most ``workers`` jobs run ahead
of the first unfinished one, so memory stays bounded by the jobs in flight.
"""

from __future__ import annotations

import logging
import multiprocessing
import multiprocessing.connection
import os
import traceback
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from multiprocessing.context import SpawnContext
from typing import Any

from pbi.errors import SettingError

log = logging.getLogger(__name__)

ENGINES = ("pool", "ray")
#: environment variables a Ray run passes to its workers (MuJoCo's headless rendering)
RENDER_ENV = ("MUJOCO_GL", "PYOPENGL_PLATFORM")


class JobError(RuntimeError):
    """``fn(index)`` raised an exception (in a worker, whose traceback the message carries)."""

    def __init__(self, index: int, details: str) -> None:
        super().__init__(f"job {index} failed:\n{details}")
        self.index = index


class WorkerLost(RuntimeError):
    """A job's worker died more often than the engine reruns it."""


@dataclass(frozen=True)
class EngineSpec:
    """Where jobs run: ``kind`` ``pool`` or ``ray``; ``workers`` jobs at a time; ``address`` of
    an existing Ray cluster (None: a local Ray started on demand); ``max_retries`` reruns of a
    job whose worker died."""

    kind: str = "pool"
    workers: int = 1
    address: str | None = None
    max_retries: int = 3

    def __post_init__(self) -> None:
        if self.kind not in ENGINES:
            raise SettingError("engine", f"expected one of {', '.join(ENGINES)}, "
                                         f"got {self.kind!r}")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) \
                or self.workers < 1:
            raise SettingError("workers", f"expected an integer ≥ 1, got {self.workers}")
        if self.address is not None and (self.kind != "ray" or not self.address.strip()):
            raise SettingError("ray_address", "expected a Ray address (host:port, ray://host:port "
                                              f"or auto) with the ray engine, got "
                                              f"{self.address!r}")
        if not isinstance(self.max_retries, int) or self.max_retries < 0:
            raise SettingError("max_retries", f"expected an integer ≥ 0, got "
                                              f"{self.max_retries}")

    def describe(self) -> str:
        if self.kind == "ray":
            where = self.address or "local"
            return f"ray ({where}, {self.workers} task{'s' * (self.workers > 1)} in flight)"
        return f"process pool ({self.workers} worker{'s' * (self.workers > 1)})"


def map_indexed(fn: Callable[[int], Any], indices: Iterable[int],
                engine: EngineSpec | None = None) -> Iterator[tuple[int, Any]]:
    """Yield ``(i, fn(i))`` for every ``i`` of ``indices``, in that order (module docstring).

    Closing the iterator early (or an exception in the consumer) stops the workers.
    """
    engine = engine or EngineSpec()
    order = list(indices)
    if len(set(order)) != len(order):
        raise SettingError("indices", "expected distinct indices")
    if not order:
        return iter(())
    if engine.kind == "ray":
        return _map_ray(fn, order, engine)
    if engine.workers == 1 or len(order) == 1:
        return ((i, fn(i)) for i in order)
    return _map_pool(fn, order, engine)


# --------------------------------------------------------------------------- process pool
def _pool_worker(fn: Callable[[int], Any], conn: multiprocessing.connection.Connection) -> None:
    while True:
        try:
            i = conn.recv()
        except EOFError:  # the parent is gone
            return
        if i is None:
            return
        try:
            result = fn(i)
        except BaseException:  # reported to the parent, which raises JobError
            conn.send(("error", i, traceback.format_exc()))
            return
        conn.send(("ok", i, result))


class _Worker:
    def __init__(self, ctx: SpawnContext, fn: Callable[[int], Any]) -> None:
        self.conn, child = ctx.Pipe()
        self.proc = ctx.Process(target=_pool_worker, args=(fn, child), daemon=True)
        self.proc.start()
        child.close()
        self.index: int | None = None

    def give(self, i: int) -> None:
        self.index = i
        self.conn.send(i)

    def stop(self) -> None:
        if self.proc.is_alive():
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.proc.join(timeout=2)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(timeout=5)
        self.conn.close()


def _map_pool(fn: Callable[[int], Any], order: list[int],
              engine: EngineSpec) -> Iterator[tuple[int, Any]]:
    ctx = multiprocessing.get_context("spawn")
    todo = deque(order)
    done: dict[int, Any] = {}
    deaths: dict[int, int] = {}
    position = {i: p for p, i in enumerate(order)}
    next_pos = 0
    n = min(engine.workers, len(order))
    workers = [_Worker(ctx, fn) for _ in range(n)]
    try:
        while next_pos < len(order):
            while next_pos < len(order) and order[next_pos] in done:
                i = order[next_pos]
                next_pos += 1
                yield i, done.pop(i)
            if next_pos == len(order):
                break
            for w in workers:  # keep at most n jobs ahead of the first unfinished one
                if w.index is None and todo and position[todo[0]] < next_pos + n:
                    w.give(todo.popleft())
            busy = [w for w in workers if w.index is not None]
            ready = multiprocessing.connection.wait(
                [w.conn for w in busy] + [w.proc.sentinel for w in busy])
            for k, w in enumerate(workers):
                if w.index is None or (w.conn not in ready and w.proc.sentinel not in ready):
                    continue
                msg = None
                try:
                    if w.conn.poll():
                        msg = w.conn.recv()
                except (EOFError, OSError):
                    msg = None
                if msg is not None:
                    kind, i, payload = msg
                    if kind == "error":
                        raise JobError(i, payload)
                    done[i] = payload
                    w.index = None
                    continue
                if w.proc.is_alive():  # woken by the pipe without a message: wait again
                    continue
                i = w.index
                deaths[i] = deaths.get(i, 0) + 1
                log.warning("the worker running job %d died (exit code %s); %s", i,
                            w.proc.exitcode, "running it again" if deaths[i] <= engine.max_retries
                            else "giving up")
                if deaths[i] > engine.max_retries:
                    raise WorkerLost(f"job {i}: its worker died {deaths[i]} times")
                w.index = None
                w.stop()
                todo.appendleft(i)
                workers[k] = _Worker(ctx, fn)
    finally:
        for w in workers:
            w.stop()


# --------------------------------------------------------------------------- Ray
def _ray_call(fn: Callable[[int], Any], i: int) -> tuple[str, Any]:
    try:
        return "ok", fn(i)
    except Exception:  # an error of the job, not of the worker: reported, not retried
        return "error", traceback.format_exc()


def _map_ray(fn: Callable[[int], Any], order: list[int],
             engine: EngineSpec) -> Iterator[tuple[int, Any]]:
    import ray  # optional dependency (the `ray` extra): only the ray engine needs it

    started = False
    pending: dict[Any, int] = {}
    if not ray.is_initialized():
        # the workers render as this process does (headless EGL), on any node
        env = {k: os.environ[k] for k in RENDER_ENV if k in os.environ}
        runtime_env = {"env_vars": env} if env else None
        if engine.address is None:  # "local": a new instance even if `ray start` ran here
            ray.init(address="local", num_cpus=engine.workers, include_dashboard=False,
                     log_to_driver=False, configure_logging=False, runtime_env=runtime_env)
        else:
            ray.init(address=engine.address, log_to_driver=False, configure_logging=False,
                     runtime_env=runtime_env)
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=engine.max_retries)(_ray_call)
        fn_ref = ray.put(fn)
        done: dict[int, Any] = {}
        next_submit = 0
        next_pos = 0
        n = engine.workers
        while next_pos < len(order):
            while next_submit < len(order) and next_submit < next_pos + n:
                pending[remote.remote(fn_ref, order[next_submit])] = order[next_submit]
                next_submit += 1
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                i = pending.pop(ref)
                try:
                    kind, payload = ray.get(ref)
                except ray.exceptions.WorkerCrashedError as exc:
                    raise WorkerLost(f"job {i}: its worker died {engine.max_retries + 1} "
                                     "times") from exc
                except ray.exceptions.RayError as exc:  # e.g. pbi missing on a node
                    raise JobError(i, str(exc)) from exc
                if kind == "error":
                    raise JobError(i, payload)
                done[i] = payload
            while next_pos < len(order) and order[next_pos] in done:
                i = order[next_pos]
                next_pos += 1
                yield i, done.pop(i)
    finally:
        for ref in pending:
            ray.cancel(ref, force=True)
        if started:
            ray.shutdown()
