"""What a user sees of the kernels' cache: whether this version is in it (so that a tool can
say, before minutes of silence, that it is compiling), and the caches other versions left.

Apart from :mod:`crane_dynamics.model.jit_cache` (how and where numba caches the kernels) on
purpose: that file is one of the kernel sources whose hash keys the cache, so any edit to it
recompiles every kernel; nothing here changes what is compiled.
"""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import numba

from crane_dynamics.model.jit_cache import SOURCE_HASH, PackageCacheLocator, cache_root


def _package_owns_the_cache() -> bool:
    """Whether the kernels are cached by :class:`PackageCacheLocator` (not by the user's own
    numba settings, nor by numba's locators where the cache root cannot be written) and
    compiled at all (not ``NUMBA_DISABLE_JIT``)."""
    if (
        os.environ.get("NUMBA_CACHE_DIR")
        or os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES")
        or getattr(numba.config, "DISABLE_JIT", False)
    ):  # not in numba's stubs
        return False
    existing = PackageCacheLocator.root
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    return os.access(existing, os.W_OK)


def kernels_cached() -> bool | None:
    """Whether this version of the kernels is in the cache, so that the first step loads it
    (seconds) instead of compiling it (minutes); None where the package does not know (the
    user's ``NUMBA_CACHE_DIR`` or locators, an unwritable cache root, or the JIT disabled).
    The step's index file stands for them all: every entry point compiles the step."""
    if not _package_owns_the_cache():
        return None
    return any((PackageCacheLocator.root / "dynamics").glob("dynamics.drive_step-*.nbi"))


def cold_start_notice() -> str | None:
    """One line for a user about to wait for the kernels to compile; None if they need not."""
    if kernels_cached() is not False:
        return None
    return (
        "compiling the model's kernels: the first run after an install or a change of the "
        f"model takes 1-3 minutes; later runs load them from {PackageCacheLocator.root}"
    )


def announce_compiling(program: str = "crane-dynamics") -> None:
    """For a command-line tool about to step the model: the :func:`cold_start_notice` on
    stderr, if there is one, so that the minutes of silence are explained."""
    notice = cold_start_notice()
    if notice is not None:
        print(
            f"{program}: {notice} (`crane-dynamics compile` does it ahead)",
            file=sys.stderr,
            flush=True,
        )


def other_versions(root: Path | None = None) -> list[Path]:
    """The cache directories under ``root`` (default: this user's) of other versions of the
    kernel sources than this one, left behind by upgrades and edits (each about 9 MB)."""
    root = cache_root() if root is None else root
    if not root.is_dir():
        return []
    return sorted(
        path
        for path in root.iterdir()
        if path.is_dir()
        and path.name != SOURCE_HASH
        and len(path.name) == 16
        and all(c in "0123456789abcdef" for c in path.name)
    )


def remove_other_versions(root: Path | None = None) -> tuple[int, int]:
    """Delete :func:`other_versions`; returns (directories, bytes) removed. An install of
    another version that still used one compiles again on its next run."""
    removed, size = 0, 0
    for path in other_versions(root):
        size += sum(f.stat().st_size for f in path.rglob("*") if f.is_file())
        shutil.rmtree(path, ignore_errors=True)
        removed += 1
    return removed, size
