"""``crane-dynamics linearize``: the linear model at a hook height, written for a controller
design tool.

``crane-dynamics linearize CRANE.yaml --height Z [--dt DT] --out model.npz`` (or ``.mat``,
MATLAB's format through scipy.io) writes the continuous model, the discrete one at ``--dt``,
their signal names and units and the operating point
(:func:`crane_dynamics.model.linear.linearize`; the arrays are
:meth:`~crane_dynamics.model.linear.Linearization.arrays`), and prints the operating point
and the model's swing periods.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from crane_dynamics import package_data
from crane_dynamics.errors import ConfigError
from crane_dynamics.model import linear
from crane_dynamics.model.compiled import load_crane
from crane_dynamics.model.kernel_cache import announce_compiling
from crane_dynamics.outputs import check_output, temporary_sibling

DEFAULT_CONFIG = package_data.config_file(package_data.DEFAULT_CRANE_FILE)
FORMATS = (".npz", ".mat")


def _write(path: Path, arrays: dict[str, Any]) -> None:
    temp: Path | None = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        temp = temporary_sibling(path)
        if path.suffix == ".npz":
            with open(temp, "wb") as handle:
                np.savez(handle, **arrays)
        else:
            from scipy.io import savemat

            # Names as cell arrays of strings (MATLAB: model.continuous_states{1}).
            mat = {
                k: (np.array(list(v), dtype=object) if v.dtype.kind == "U" else v)
                for k, v in arrays.items()
            }
            savemat(str(temp), mat, oned_as="column")
        os.replace(temp, path)
    except OSError as exc:
        if temp is not None:
            temp.unlink(missing_ok=True)
        raise ConfigError(
            "--out", str(path), f"cannot be written ({exc.strerror or exc})"
        ) from None


def _linearize(args: argparse.Namespace) -> int:
    out = None
    if args.out is not None:
        out = check_output(args.out, "--out", [args.config])
        if out.suffix not in FORMATS:
            raise ConfigError("--out", args.out, "must end in .npz or .mat")
    announce_compiling()
    crane = load_crane(args.config)
    result = linear.linearize(
        crane,
        args.height,
        args.dt,
        trolley_speed=args.trolley_speed,
        trolley_acceleration=args.trolley_acceleration,
        bridge_speed=args.bridge_speed,
    )
    op = result.operating_point
    print(
        f"linear model of {crane.name} at hook z {op.hook_position[2]:.3f} m "
        f"(trolley frame {np.array2string(op.hook_position_trolley, precision=4)}), "
        f"span tension {op.tension:.0f} N"
    )
    values = np.linalg.eigvals(result.continuous.A)
    periods = sorted((2 * math.pi / v.imag for v in values if v.imag > 1e-9), reverse=True)
    print("periods (s): " + ", ".join(f"{p:.4f}" for p in periods))
    for system in (result.continuous, result.discrete):
        if system is not None:
            kind = "continuous" if not system.dt else f"discrete at dt {system.dt:g} s"
            print(
                f"{kind}: {len(system.states)} states, {len(system.inputs)} inputs "
                f"({', '.join(system.inputs)}), {len(system.outputs)} outputs"
            )
    if out is not None:
        _write(out, result.arrays())
        print(f"model: {out}")
    return 0


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r}: must be finite")
    return value


def _positive(text: str) -> float:
    value = _finite(text)
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"{text!r}: must be > 0")
    return value


def add_command(commands: Any) -> None:
    """Register the ``linearize`` subcommand."""
    parser = commands.add_parser(
        "linearize",
        help="the linear model (state space) at a hook height",
        description="The crane's linear model about its equilibrium at a hook height: "
        "continuous and, with --dt, discrete state space, with named signals and units "
        "(docs/control.md).",
    )
    parser.add_argument(
        "config", nargs="?", default=str(DEFAULT_CONFIG), help="crane YAML (default: the paper's)"
    )
    parser.add_argument(
        "--height", type=_finite, required=True, metavar="Z", help="hook height (m, world z)"
    )
    parser.add_argument("--dt", type=_positive, metavar="DT", help="discrete model's step (s)")
    parser.add_argument("--out", metavar="FILE", help="write the model (.npz or .mat)")
    parser.add_argument(
        "--trolley-speed", type=_finite, default=0.0, help="operating trolley speed (m/s)"
    )
    parser.add_argument(
        "--trolley-acceleration",
        type=_finite,
        default=0.0,
        help="operating trolley acceleration (m/s^2)",
    )
    parser.add_argument(
        "--bridge-speed", type=_finite, default=0.0, help="operating slewing speed (rad/s)"
    )
    parser.set_defaults(func=_linearize)
