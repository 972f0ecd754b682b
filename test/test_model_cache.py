"""The kernels' cache as a user meets it: a tool says before it compiles (minutes of silence
otherwise), says nothing once the kernels are cached, `crane-dynamics compile` fills the
cache ahead, and `--prune` removes what other versions left and nothing else."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import crane_dynamics as cd
from crane_dynamics.model import kernel_cache
from crane_dynamics.model.jit_cache import SOURCE_HASH

pytestmark = pytest.mark.slow

PROBE = (
    "import json; from crane_dynamics.model import kernel_cache as k, jit_cache as j; "
    "print(json.dumps([k.kernels_cached(), k.cold_start_notice(), str(j.PackageCacheLocator.root)]))"
)


def probe(**env: str) -> tuple[bool | None, str | None, str]:
    """What a fresh interpreter with ``env`` added says of the cache (nothing is compiled)."""
    environment = {
        k: v
        for k, v in os.environ.items()
        if k not in ("NUMBA_CACHE_DIR", "NUMBA_CACHE_LOCATOR_CLASSES")
    }
    environment.update(env)
    out = subprocess.run(
        [sys.executable, "-c", PROBE],
        capture_output=True,
        text=True,
        env=environment,
        check=True,
        timeout=120,
    )
    cached, notice, root = json.loads(out.stdout)
    return cached, notice, root


def test_an_empty_cache_is_announced_with_where_it_goes(tmp_path: Path) -> None:
    cached, notice, root = probe(XDG_CACHE_HOME=str(tmp_path))
    assert cached is False
    assert root == str(tmp_path / "crane_dynamics" / "numba" / SOURCE_HASH)
    assert notice is not None and "compiling the model's kernels" in notice and root in notice


def test_a_warm_cache_is_not_announced(example_crane) -> None:
    cd.Simulator(example_crane).step(0.1, 0.02)  # compiled or loaded into this user's cache
    assert kernel_cache.kernels_cached() is True
    assert probe()[:2] == (True, None)


def test_the_users_own_numba_cache_is_not_second_guessed(tmp_path: Path) -> None:
    assert probe(NUMBA_CACHE_DIR=str(tmp_path))[:2] == (None, None)
    assert probe(XDG_CACHE_HOME=str(tmp_path), NUMBA_DISABLE_JIT="1")[:2] == (None, None)


def test_a_tool_says_it_is_compiling_before_it_does(tmp_path: Path) -> None:
    """`modes` on an empty cache says so on stderr before the minutes of compiling (the test
    stops it there; loading the crane already compiles); with a bad crane file the error is
    still one line, after the notice."""
    environment = dict(os.environ, XDG_CACHE_HOME=str(tmp_path / "cache"))
    command = [sys.executable, "-m", "crane_dynamics.cli", "modes"]
    process = subprocess.Popen(
        [*command, "--heights", "-20"],
        stderr=subprocess.PIPE,
        stdout=subprocess.DEVNULL,
        text=True,
        env=environment,
    )
    try:
        assert process.stderr is not None
        first = process.stderr.readline()
    finally:
        process.kill()
        process.wait()
    assert first.startswith("crane-dynamics: compiling the model's kernels"), first
    assert str(tmp_path / "cache") in first and "crane-dynamics compile" in first
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [\n")
    out = subprocess.run(
        [*command, str(bad)], capture_output=True, text=True, env=environment, timeout=120
    )
    assert out.returncode == 2
    notice, error = out.stderr.strip().splitlines()
    assert notice == first.strip() and error.startswith("crane-dynamics: error:")
    assert str(bad) in error


def test_compile_on_a_warm_cache_loads_and_says_where(example_crane) -> None:
    cd.Simulator(example_crane).step(0.1, 0.02)
    out = subprocess.run(
        [sys.executable, "-m", "crane_dynamics.cli", "compile"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    assert "already compiled: loaded from" in out.stdout and SOURCE_HASH in out.stdout
    assert "compiling" not in out.stderr


def test_prune_removes_the_other_versions_only(tmp_path: Path) -> None:
    root = tmp_path / "numba"
    older = root / "0123456789abcdef" / "dynamics"
    older.mkdir(parents=True)
    (older / "dynamics.drive_step-660.py311.1.nbc").write_bytes(b"x" * 1000)
    (root / SOURCE_HASH / "dynamics").mkdir(parents=True)
    (root / "not-a-version").mkdir()
    (root / "0123456789abcdeX").mkdir()  # not a source hash: left alone
    assert kernel_cache.other_versions(root) == [root / "0123456789abcdef"]
    assert kernel_cache.remove_other_versions(root) == (1, 1000)
    assert sorted(p.name for p in root.iterdir()) == sorted(
        [SOURCE_HASH, "not-a-version", "0123456789abcdeX"]
    )
    assert kernel_cache.other_versions(tmp_path / "missing") == []
