"""Errors that pbi reports to its users.

Every error raised for bad input is a :class:`PbiError` whose message names the file, field or
argument and says what was expected. The CLI prints these as ``pbi: error: <message>`` and exits
with status 2; anything else is a bug and keeps its traceback.
"""

from __future__ import annotations


class PbiError(Exception):
    """Bad input or an unusable configuration, described for the user."""


class InputError(PbiError):
    """A file, field or argument does not have the expected form.

    ``where`` names the place (``"scenarios/x.yaml: objects[2].size"``), ``message`` what is
    wrong and what was expected.
    """

    def __init__(self, where: str, message: str) -> None:
        self.where = where
        self.message = message
        super().__init__(f"{where}: {message}" if where else message)


class SettingError(InputError):
    """A setting has a value it does not accept. ``where`` is the setting's name (``horizon``,
    ``policy.tower_bias``); a command line that set it from a flag names the flag too."""
