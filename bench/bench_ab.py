"""A/B of two versions of the package's step in one process: the paper's lift, in turns.

Each version (a git revision, or a folder holding a ``crane_dynamics`` package) is copied
under a name of its own (``cd_a``, ``cd_b``: its imports renamed), so both live in one
process and step the paper's crane in alternating turns of 250 steps: both see the machine
at the same speed, and the median of the paired turn ratios is the comparison. It prints the
per-step time of each and the ratio B / A, with the drum driven at dt 0.02 s, tracking on and
off, one RATTLE step a ``dt`` (``integrator="rattle"`` where the version has integrators).
The first run of a version compiles its kernels (minutes; cached after).

    .venv/bin/python bench/bench_ab.py HEAD~3 HEAD      # or folders holding crane_dynamics/
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
TURN = 250  # steps a turn: long enough to time, short enough to pair many
DT = 0.02


def materialise(version: str, name: str, root: Path) -> None:
    """Copy ``version`` (a folder with crane_dynamics/, or a git revision) to root/name."""
    target = root / name
    folder = Path(version)
    if (folder / "crane_dynamics").is_dir():
        shutil.copytree(folder / "crane_dynamics", target)
    else:
        archive = subprocess.run(
            ["git", "-C", str(REPO), "archive", version, "crane_dynamics"],
            check=True,
            capture_output=True,
        ).stdout
        with tempfile.TemporaryDirectory() as scratch:
            subprocess.run(["tar", "-x", "-C", scratch], input=archive, check=True)
            shutil.copytree(Path(scratch) / "crane_dynamics", target)
    for path in target.rglob("*.py"):
        text = path.read_text()
        path.write_text(text.replace("crane_dynamics", name))


def lift(package: object, track: bool) -> object:
    """The paper's crane reset at rest, stepped one RATTLE step a ``dt`` in either version
    (a version with integrator options is asked for its plain step)."""
    simulator = package.Simulator  # type: ignore[attr-defined]
    options = (
        {"integrator": "rattle"} if "integrator" in inspect.signature(simulator).parameters else {}
    )
    sim = simulator(
        package.load_crane(REPO / "config" / "polar_crane.yaml"),  # type: ignore[attr-defined]
        track_equilibrium=track,
        **options,
    )
    sim.reset(at_equilibrium=True)
    return sim


def turn(sim: object, steps: int) -> float:
    start = time.perf_counter()
    for _ in range(steps):
        sim.step(0.9, DT)  # type: ignore[attr-defined]
    return (time.perf_counter() - start) / steps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("a", help="version A: a git revision or a folder with crane_dynamics/")
    parser.add_argument("b", help="version B, likewise")
    parser.add_argument("--turns", type=int, default=40, help="paired turns per case (40)")
    args = parser.parse_args()
    root = Path(tempfile.mkdtemp(prefix="crane_ab_"))
    materialise(args.a, "cd_a", root)
    materialise(args.b, "cd_b", root)
    sys.path.insert(0, str(root))
    packages = [importlib.import_module("cd_a"), importlib.import_module("cd_b")]
    print(f"A = {args.a}, B = {args.b}; the paper's crane, drum 0.9 rad/s, dt {DT} s")
    for track in (True, False):
        sims = [lift(p, track) for p in packages]
        for sim in sims:
            turn(sim, 50)  # warm: the kernels loaded, the caches hot
        times: list[list[float]] = [[], []]
        for i in range(args.turns):
            order = (0, 1) if i % 2 == 0 else (1, 0)
            for k in order:
                if sims[k].t > 200.0:  # type: ignore[attr-defined]
                    sims[k] = lift(packages[k], track)
                times[k].append(turn(sims[k], TURN))
        a, b = np.array(times[0]), np.array(times[1])
        print(
            f"tracking {'on ' if track else 'off'}: A {np.median(a) * 1e6:6.1f} us, "
            f"B {np.median(b) * 1e6:6.1f} us a step; B / A {np.median(b / a):.3f} "
            f"(paired turns: quartiles {np.quantile(b / a, 0.25):.3f}-"
            f"{np.quantile(b / a, 0.75):.3f})"
        )
    shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
