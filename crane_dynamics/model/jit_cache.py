"""Where numba keeps the compiled kernels: one directory per version of the model's sources.

numba invalidates a cached function when its own file changes, not when a function it calls
in another file does. Keying the whole cache on a hash of every ``.py`` file of this package
makes a changed model recompile as a whole (a cold start), and never load a stale kernel.
A user's ``NUMBA_CACHE_DIR`` is respected (then the user owns invalidation).
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numba

PACKAGE_DIR = Path(__file__).resolve().parent


def source_hash() -> str:
    """A short hash of every Python source file of the model package."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.glob("*.py")):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_root() -> Path:
    """The per-user cache root (XDG_CACHE_HOME, else ~/.cache), falling back to /tmp."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "crane_dynamics" / "numba"


def configure() -> None:
    """Point numba's cache at the directory of this version of the sources."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    directory = cache_root() / source_hash()
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError:
        directory = Path("/tmp") / "crane_dynamics-numba" / source_hash()
        directory.mkdir(parents=True, exist_ok=True)
    numba.config.CACHE_DIR = str(directory)
