"""User-facing errors.

A :class:`BodydeskError` carries one sentence (or two) that names the file or device and says
what to do. Commands catch it at the top level, print ``bodydesk: <message>`` on stderr and exit
with :attr:`BodydeskError.exit_code`; no traceback is shown for these.
"""

from __future__ import annotations


class BodydeskError(Exception):
    """An error caused by the user's input or machine, with a message meant for them."""

    exit_code: int = 2

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.message = message

    def __str__(self) -> str:  # pragma: no cover - trivial
        return self.message


class InputError(BodydeskError):
    """A file (recording, calibration, profile, image) that is missing, unreadable or invalid."""


class DeviceError(BodydeskError):
    """A camera or other device that is missing, busy or misbehaving."""

    exit_code = 3


class ConfigError(BodydeskError):
    """A configuration or profile file that cannot be used."""


class BodydeskWarning(UserWarning):
    """Warnings of the project's own; the test suite turns these into errors."""
