"""``crane-dynamics compile``: compile the model's kernels now, not on the first run.

numba compiles the kernels the first time a simulator steps after an install or a change of
the model (1-3 minutes on two cores) and caches them per user
(:mod:`crane_dynamics.model.jit_cache`; :mod:`crane_dynamics.model.kernel_cache` knows
whether they are there). Run this once after installing (in a container image's build, or
before the first ``ros2 launch``) so that the node, the simulations and the studies start in
seconds. ``--prune`` also deletes the caches of other versions of the kernels.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from crane_dynamics import package_data
from crane_dynamics.model import kernel_cache
from crane_dynamics.model.compiled import load_crane
from crane_dynamics.model.jit_cache import PackageCacheLocator, cache_root
from crane_dynamics.model.simulator import Simulator
from crane_dynamics.model.state import readout

DEFAULT_CONFIG = package_data.config_file(package_data.DEFAULT_CRANE_FILE)


def compile_kernels(config: str | Path = DEFAULT_CONFIG) -> None:
    """Run every compiled path of the model once on the crane of ``config``: the start at
    an equilibrium, the step with tracking (drum speed and prescribed height), the readout of
    a state, an equilibrium at a hook height and the small-oscillation modes. The kernels
    take the same argument types for every crane, so one crane compiles them for all."""
    crane = load_crane(config)
    sim = Simulator(crane)
    start = sim.reset(at_equilibrium=True)
    state = sim.step(0.1, 0.02)
    readout(state)
    height = float(start.hook_position[2])
    sim.step_hoist(float(state.hook_position[2]) + 1e-4, 0.02)
    sim.equilibrium(hook_height=height)
    sim.modes(height)


def _compile(args: argparse.Namespace) -> int:
    cached = kernel_cache.kernels_cached()
    where = PackageCacheLocator.root
    if cached is None:
        print(
            "the kernels are cached by numba's own settings (NUMBA_CACHE_DIR, "
            "NUMBA_CACHE_LOCATOR_CLASSES) or not compiled (NUMBA_DISABLE_JIT): compiling "
            "them there",
            file=sys.stderr,
        )
    elif not cached:
        print(f"compiling the model's kernels into {where} (1-3 minutes)", file=sys.stderr)
    started = time.perf_counter()
    compile_kernels(args.config)
    seconds = time.perf_counter() - started
    if cached:
        print(f"the kernels were already compiled: loaded from {where} in {seconds:.1f} s")
    else:
        print(
            f"kernels compiled in {seconds:.0f} s"
            + (f" into {where}" if cached is not None else "")
        )
    if args.prune:
        removed, size = kernel_cache.remove_other_versions()
        print(
            f"removed {removed} cache(s) of other versions of the kernels "
            f"({size / 1e6:.0f} MB) from {cache_root()}"
        )
    return 0


def add_command(commands: Any) -> None:
    """Register the ``compile`` subcommand."""
    parser = commands.add_parser(
        "compile",
        help="compile the model's kernels now (not on the first run)",
        description="Compile the model's kernels now, not on the first run. The cache is per "
        "user and per version of the kernels' sources; every crane file uses the "
        "same kernels.",
    )
    parser.add_argument(
        "config",
        nargs="?",
        default=str(DEFAULT_CONFIG),
        help="crane YAML to run them on (default: the paper's crane)",
    )
    parser.add_argument(
        "--prune",
        action="store_true",
        help="also delete the caches of other versions of the kernels",
    )
    parser.set_defaults(func=_compile)
