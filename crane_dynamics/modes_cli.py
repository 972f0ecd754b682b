"""``crane-dynamics modes``: the block's small-oscillation periods over the lift.

Controller designers need the swing period against the hook height: this prints, for heights
from the lowest to the highest the drum and the two-block clearance allow (or the heights
given), the periods of the five modes of the block on its inextensible rope, from the exact
linearisation of the model (:mod:`crane_dynamics.model.modes`), and with ``--shapes`` the mode
shapes at each height.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from crane_dynamics import package_data
from crane_dynamics.model.compiled import load_crane
from crane_dynamics.model.kernel_cache import announce_compiling
from crane_dynamics.model.simulator import Simulator

DEFAULT_CONFIG = package_data.config_file(package_data.DEFAULT_CRANE_FILE)
COLUMNS = ("x swing", "y swing", "yaw", "roll", "pitch")


def _modes(args: argparse.Namespace) -> int:
    announce_compiling()  # loading the crane checks its geometry with the kernels
    crane = load_crane(args.config)
    sim = Simulator(crane, track_equilibrium=False)
    if args.heights:
        heights = [float(z) for z in args.heights]
    else:
        low, high = sim.reachable_heights()
        heights = list(np.arange(high, low, -args.step)) + [low]
    print(f"small-oscillation periods (s) of {crane.name}, drum held, {crane.total_mass:.0f} kg")
    print(f"{'hook z (m)':>10} " + " ".join(f"{name:>9}" for name in COLUMNS))
    for height in heights:
        result = sim.modes(height)
        print(
            f"{result.hook_height:10.3f} "
            + " ".join(f"{result.period(name):9.4f}" for name in COLUMNS)
        )
        if args.shapes:
            for label, shape in zip(result.labels[:5], result.shapes[:5]):
                print(
                    f"{'':10}   {label:<8} com {np.array2string(shape[:3], precision=4)} "
                    f"rotation {np.array2string(shape[3:], precision=4)}"
                )
    return 0


def add_command(commands: Any) -> None:
    """Register the ``modes`` subcommand."""
    parser = commands.add_parser(
        "modes",
        help="the block's small-oscillation periods over the lift",
        description="The block's small-oscillation periods over the lift, from the exact "
        "linearisation of the model.",
    )
    parser.add_argument(
        "config",
        nargs="?",
        default=str(DEFAULT_CONFIG),
        help="crane YAML (default: the paper's crane)",
    )
    parser.add_argument("--heights", nargs="+", metavar="Z", help="hook heights (m)")
    parser.add_argument(
        "--step",
        type=float,
        default=2.5,
        help="height step over the reachable range (m, default 2.5)",
    )
    parser.add_argument("--shapes", action="store_true", help="print the mode shapes too")
    parser.set_defaults(func=_modes)
