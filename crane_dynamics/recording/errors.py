"""The recording layer's exception, :class:`crane_dynamics.errors.RecordingError`.

It derives from :class:`crane_dynamics.errors.CraneError`, so a caller that catches the
package's errors also catches recording failures. The message always names the file.
"""

from crane_dynamics.errors import RecordingError

__all__ = ["RecordingError"]
