"""The ``crane-dynamics`` command: simulate a scenario (and the recording tools' subcommands).

Errors in the user's input end the command with one line on stderr and exit code 2; a model
fault (slack rope, two-blocking, drum limits, solver) with exit code 3 after writing what was
computed up to the last good state.
"""

from __future__ import annotations

import argparse
import csv
import sys
from contextlib import ExitStack
from pathlib import Path

from tqdm import tqdm

from crane_dynamics import __version__, table
from crane_dynamics.errors import ConfigError, CraneError, CraneFault
from crane_dynamics.model.config import load_crane
from crane_dynamics.scenario import SummaryBuilder, load_scenario, run_scenario

PACKAGE_ROOT = Path(__file__).resolve().parent


def default_scenario() -> Path:
    """The paper's lift: from the source tree, or from the installed share directory."""
    candidates = [PACKAGE_ROOT.parent / "config" / "scenarios" / "paper_lift.yaml"]
    try:
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory("crane_dynamics")) / "config" /
                          "scenarios" / "paper_lift.yaml")
    except Exception:  # noqa: BLE001 - no ament index here: the source tree is the answer
        pass
    for candidate in candidates:
        if candidate.exists():
            return candidate
    return candidates[0]


def _simulate(args: argparse.Namespace) -> int:
    scenario = load_scenario(args.scenario, crane_override=args.config)
    crane = load_crane(scenario.crane_path)
    if args.csv is None:
        args.csv = str(Path("out") / f"{scenario.name}.csv")
    builder = SummaryBuilder()
    steps = int(round(scenario.profile.duration / scenario.step))
    print(f"simulating {scenario.name} on {crane.name}: {scenario.profile.duration:.1f} s in "
          f"{steps} steps of {scenario.step:g} s ({scenario.mode})", file=sys.stderr)
    fault: CraneFault | None = None
    with ExitStack() as stack:
        writer = None
        if args.csv:
            Path(args.csv).parent.mkdir(parents=True, exist_ok=True)
            handle = stack.enter_context(open(args.csv, "w", newline="", encoding="utf-8"))
            writer = csv.writer(handle)
            writer.writerow(table.columns(crane))
        recorder = None
        if args.out:
            from crane_dynamics.recording.scenario_recorder import open_scenario_recorder

            recorder = stack.enter_context(open_scenario_recorder(args.out, scenario, crane))
        progress = stack.enter_context(tqdm(total=steps, unit="step", disable=args.quiet,
                                            file=sys.stderr, mininterval=0.5))
        try:
            for record in run_scenario(scenario, crane):
                if recorder is not None:
                    recorder.record_step(record)
                if record.is_output:
                    builder.add(record.state)
                    if writer is not None:
                        writer.writerow([f"{v:.9g}" for v in table.row(record.state)])
                if record.state.t > 0.0:
                    progress.update(1)
        except CraneFault as exc:
            fault = exc
    for line in builder.build().lines(crane):
        print(line)
    if args.csv:
        print(f"state table: {args.csv}")
    if args.out:
        print(f"recording: {args.out}")
    if fault is not None:
        last = fault.last_good_state
        print(f"crane-dynamics: fault ({fault.code}): {fault}; stopped at t = "
              f"{last.t:.3f} s", file=sys.stderr)
        return 3
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="crane-dynamics",
        description="Hook-block dynamics of a polar crane, rope by rope and pulley by pulley.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    simulate = commands.add_parser(
        "simulate", help="run a scenario and print the lift summary",
        description="Run a scenario (crane, start pose, drive profile) and print the summary: "
                    "lateral deviation per 10 m of lift against the 5 mm requirement, peak "
                    "tensions and pulley speeds, rope-length error. The CSV columns are "
                    "documented in crane_dynamics/table.py.")
    simulate.add_argument("scenario", nargs="?", default=str(default_scenario()),
                          help="scenario YAML (default: the paper's lift)")
    simulate.add_argument("--config", metavar="FILE", help="run on this crane file instead")
    simulate.add_argument("--csv", metavar="FILE",
                          help="the state table, one row per output step (default: "
                               "out/<scenario name>.csv; '' for none)")
    simulate.add_argument("--out", metavar="RUN.mcap", help="record the run as MCAP")
    simulate.add_argument("--quiet", action="store_true", help="no progress bar")
    simulate.set_defaults(func=_simulate)
    try:
        from crane_dynamics.recording.cli import add_commands
    except ImportError:
        pass
    else:
        add_commands(commands)
    from crane_dynamics.study.cli import add_command as add_study_command

    add_study_command(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ConfigError as exc:
        print(f"crane-dynamics: error: {exc}", file=sys.stderr)
        return 2
    except CraneError as exc:
        print(f"crane-dynamics: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("crane-dynamics: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
