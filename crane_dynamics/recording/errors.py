"""The recording layer's exception.

:class:`RecordingError` derives from :class:`crane_dynamics.errors.CraneError`, so a caller that
catches the package's errors also catches recording failures (an unwritable path, a full disk, a
file that is not a crane run). The message always names the file.
"""

from __future__ import annotations

from pathlib import Path

from crane_dynamics.errors import CraneError


class RecordingError(CraneError):
    """Writing or reading a run file failed. ``path`` is the file, ``reason`` the cause."""

    def __init__(self, path: str | Path, reason: str):
        self.path = str(path)
        self.reason = reason
        super().__init__(f"{self.path}: {reason}")
