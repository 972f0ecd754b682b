"""Output files that never harm an input and are never left half-written.

:func:`check_output` refuses an output path that names one of the run's inputs, an existing
directory, or a place under a file; :func:`replace_atomically` writes to a temporary name
beside the target and renames it over the target only when writing succeeded, so a failure
(a full disk, an exception, Ctrl-C) leaves the previous file, or none, never a cut one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import IO

from crane_dynamics.errors import ConfigError


def same_file(a: Path, b: Path) -> bool:
    """True if ``a`` and ``b`` name the same file (resolved; hard links too)."""
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)
    except OSError:
        pass
    return a.resolve() == b.resolve()


def check_output(path: str | Path, option: str, inputs: Iterable[str | Path] = ()) -> Path:
    """``path`` as a Path if it may be written; else a ConfigError naming ``option``."""
    out = Path(path)
    if str(path) == "":
        raise ConfigError(option, str(path), "must name a file")
    for given in inputs:
        if same_file(out, Path(given)):
            raise ConfigError(
                option, str(path), f"is an input of this run ({given}): refusing to overwrite it"
            )
    if out.is_dir():
        raise ConfigError(option, str(path), "is a directory, not a file")
    for parent in out.parents:
        if parent.exists():
            if not parent.is_dir():
                raise ConfigError(option, str(path), f"lies under {parent}, which is a file")
            break
    return out


@contextlib.contextmanager
def replace_atomically(
    path: str | Path,
    mode: str = "w",
    newline: str | None = "",
) -> Iterator[IO[str]]:
    """Open a temporary file beside ``path`` for writing text; on a clean exit it replaces
    ``path``, on an exception it is removed. Raises OSError as the file system does."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, temp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    _as_created(fd)
    try:
        with os.fdopen(fd, mode, encoding="utf-8", newline=newline) as handle:
            yield handle
        os.replace(temp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temp)
        raise


def temporary_sibling(path: str | Path) -> Path:
    """A fresh temporary name beside ``path`` (for writers that open the file themselves)."""
    target = Path(path)
    fd, temp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    _as_created(fd)
    os.close(fd)
    return Path(temp)


def _as_created(fd: int) -> None:
    """Give a temporary file the mode ``open`` would have given the output (0666 less the
    umask): mkstemp makes it 0600, which the rename would carry to the output."""
    os.fchmod(fd, 0o666 & ~_umask())


def _umask() -> int:
    """The process's umask, read without setting it where Linux shows it (setting it, even
    back at once, is seen by every thread)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    umask = os.umask(0o022)
    os.umask(umask)
    return umask
