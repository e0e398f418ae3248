"""From the command line's flags to pbi's settings, and back in error messages.

Settings are validated once, in their dataclasses, and a bad value raises
:class:`~pbi.errors.SettingError` naming the setting. A command that set the setting from a flag
wraps the construction in :func:`naming_flags`, so that the user reads which flag to change.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from contextlib import contextmanager

from pbi.errors import InputError, SettingError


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
