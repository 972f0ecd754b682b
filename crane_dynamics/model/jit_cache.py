"""How numba compiles the kernels (:data:`KERNEL_OPTIONS`), and where it keeps them: one
directory per version of the model's sources.

numba's own cache locators key a cached function on its file's path and contents, which has
two faults for this package: a change in a function it calls from another file leaves it
stale, and every copy of the package (the source tree, a colcon install, a wheel) compiles
for itself (a minute on this machine's cores). :class:`PackageCacheLocator`, registered through
numba's ``CACHE_LOCATOR_CLASSES`` setting, keys every kernel of this package on a hash of all
its kernel files instead: a changed kernel recompiles them all, and identical sources share
one cache wherever they are installed. A user's ``NUMBA_CACHE_DIR`` or
``NUMBA_CACHE_LOCATOR_CLASSES`` is respected (then the user owns invalidation).

A cache that cannot be written (a read-only home, a full disk, ``NUMBA_CACHE_DIR`` somewhere
unwritable) is no reason not to run: :func:`configure` falls back to a per-user folder in the
temporary directory, and where that cannot be written either, to compiling in memory
(``cache`` off: every process compiles), saying which in one warning.
"""

from __future__ import annotations

import hashlib
import logging
import os
import tempfile
from pathlib import Path
from typing import Any

import numba
from numba.core.caching import _CacheLocator

PACKAGE_DIR = Path(__file__).resolve().parent

# Every kernel of the package is compiled with these. No Python division checks (a division
# by zero gives inf or NaN, which the step's fault checks report), and fused multiply-adds
# ("contract": one rounding instead of two; 6-12 % less per step here, A/B in one process).
# Not the other fast-math flags: nnan and ninf would let LLVM drop the finiteness checks, and
# reassociation measured no gain. With FMA the compiled kernels and the same source run as
# plain Python (NUMBA_DISABLE_JIT=1) differ in the last bits; a build is deterministic.
KERNEL_OPTIONS: dict[str, Any] = {"cache": True, "error_model": "numpy", "fastmath": {"contract"}}
NUMBA_DEFAULT_LOCATORS = (
    "UserProvidedCacheLocator",
    "InTreeCacheLocator",
    "UserWideCacheLocator",
    "IPythonCacheLocator",
    "ZipCacheLocator",
)


def source_hash() -> str:
    """A short hash of the model package's kernel sources: every file that compiles kernels
    (the pure-Python layers above them, the simulator and the state, can change without a
    recompile)."""
    digest = hashlib.sha256()
    for path in sorted(PACKAGE_DIR.glob("*.py")):
        text = path.read_bytes()
        if b"@numba.njit" in text:
            digest.update(path.name.encode())
            digest.update(text)
    return digest.hexdigest()[:16]


SOURCE_HASH = source_hash()


def cache_root() -> Path:
    """The per-user cache root (XDG_CACHE_HOME, else ~/.cache)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "crane_dynamics" / "numba"


class PackageCacheLocator(_CacheLocator):
    """Caches this package's kernels under ``<cache root>/<source hash>/<module>``."""

    root: Path = cache_root() / SOURCE_HASH

    def __init__(self, py_func: Any, py_file: str) -> None:
        self._lineno = py_func.__code__.co_firstlineno
        self._path = self.root / Path(py_file).stem

    def ensure_cache_path(self) -> None:
        self._path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=self._path).close()

    def get_cache_path(self) -> str:
        return str(self._path)

    def get_source_stamp(self) -> str:
        return SOURCE_HASH

    def get_disambiguator(self) -> str:
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> PackageCacheLocator | None:
        if not getattr(py_func, "__module__", "").startswith("crane_dynamics.model."):
            return None
        try:
            locator = cls(py_func, py_file)
            locator.ensure_cache_path()
        except OSError:
            return None  # an unwritable home: numba's own locators take over
        return locator


def writable(folder: Path) -> bool:
    """Whether files can be created in ``folder`` (made if missing)."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=folder).close()
    except OSError:
        return False
    return True


def fallback_root() -> Path:
    """The cache root when the user's cannot be written: a per-user folder in the temporary
    directory (lost at a reboot, so a cold start compiles again)."""
    return Path(tempfile.gettempdir()) / f"crane_dynamics-{os.getuid()}" / "numba"


def configure() -> None:
    """Register the locator, before any kernel of the package is defined; with no writable
    cache, fall back (one warning; see the module docstring)."""
    log = logging.getLogger("crane_dynamics")
    user_dir = os.environ.get("NUMBA_CACHE_DIR")
    if user_dir or os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES"):
        if user_dir and not writable(Path(user_dir)):
            KERNEL_OPTIONS["cache"] = False
            log.warning(
                f"NUMBA_CACHE_DIR={user_dir} cannot be written: the model's kernels are "
                "compiled in memory, every run (1-3 min)"
            )
        return
    wanted = PackageCacheLocator.root
    if not writable(wanted):
        fallback = fallback_root() / SOURCE_HASH
        if writable(fallback):
            PackageCacheLocator.root = fallback
            log.warning(
                f"the kernel cache {wanted} cannot be written: caching the model's kernels "
                f"in {fallback} instead"
            )
        else:
            # numba's own locators would fail the same way ("no locator available").
            KERNEL_OPTIONS["cache"] = False
            log.warning(
                f"the kernel cache {wanted} cannot be written (nor {fallback}): the model's "
                "kernels are compiled in memory, every run (1-3 min)"
            )
            return
    # numba reads the list from its config module (NUMBA_CACHE_LOCATOR_CLASSES); not in stubs.
    setattr(  # noqa: B010
        numba.config,
        "CACHE_LOCATOR_CLASSES",
        ",".join((f"{__name__}.PackageCacheLocator", *NUMBA_DEFAULT_LOCATORS)),
    )


def direct_entry(kernel: Any, *arguments: Any) -> Any:
    """The compiled overload of ``kernel`` for the types of ``arguments``, to be called without
    numba's dispatcher; ``kernel`` itself where there is none (not compiled for those types
    yet, or the JIT disabled).

    The dispatcher types every argument on every call to choose an overload: a quarter of
    the step's 2 us call, for its seven. A caller whose arguments keep their types, as the
    simulator's own arrays and counts do, can skip that; the entry point unboxes them as
    the dispatcher would, but does not type them again, so it must only ever get arguments of
    the same types (float64 C-contiguous arrays stay float64 C-contiguous arrays).
    """
    overloads = getattr(kernel, "overloads", None)
    if not overloads:
        return kernel
    signature = tuple(kernel.typeof_pyval(argument) for argument in arguments)
    result = overloads.get(signature)
    return kernel if result is None else result.entry_point
