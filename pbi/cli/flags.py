"""From the command line's flags to pbi's settings, and back in error messages.

Settings are validated once, in their dataclasses, and a bad value raises
:class:`~pbi.errors.SettingError` naming the setting. A command that set the setting from a flag
wraps the construction in :func:`naming_flags`, so that the user reads which flag to change.
"""

from __future__ import annotations

import argparse
import importlib.util
from collections.abc import Iterator, Mapping
from contextlib import contextmanager

from pbi.errors import InputError, SettingError
from pbi.sim.engine import EngineSpec


@contextmanager
def naming_flags(flags: Mapping[str, str]) -> Iterator[None]:
    """Re-raise a :class:`~pbi.errors.SettingError` for a setting in ``flags`` (setting name ->
    flag) as an :class:`~pbi.errors.InputError` that names the flag and the setting."""
    try:
        yield
    except SettingError as exc:
        flag = flags.get(exc.where)
        if flag is None:
            raise
        raise InputError(flag, f"{exc.message} (setting {exc.where})") from exc


def add_engine_flags(p: argparse.ArgumentParser) -> None:
    """``--ray`` and ``--ray-address``: where a command's numbered jobs run
    (:mod:`pbi.sim.engine`); the command adds its own ``--workers``."""
    p.add_argument("--ray", action="store_true",
                   help="run the jobs as Ray tasks on a local Ray started for the run "
                        "(needs the ray extra: pip install 'pbi[ray]')")
    p.add_argument("--ray-address", metavar="ADDR",
                   help="run the jobs on an existing Ray cluster (host:port, ray://host:port "
                        "or auto); implies --ray")


def ray_installed() -> bool:
    """Whether the optional dependency ray can be imported (without importing it)."""
    return importlib.util.find_spec("ray") is not None


def engine_from_flags(args: argparse.Namespace) -> EngineSpec:
    """The engine of ``--ray``, ``--ray-address`` and ``--workers`` (call within
    :func:`naming_flags`)."""
    ray = bool(args.ray or args.ray_address is not None)
    if ray and not ray_installed():
        raise InputError("--ray-address" if args.ray_address is not None else "--ray",
                         "needs the optional dependency ray: pip install 'pbi[ray]'")
    return EngineSpec("ray" if ray else "pool", args.workers, args.ray_address)
