"""The ``crane-dynamics`` command: simulate a scenario (and the recording tools' subcommands).

This is the top of the package: it may dispatch to the recording tools' subcommands
(:func:`crane_dynamics.recording.cli.add_commands`) and, for the ``crane_node`` executable,
to the node's entry point with the recorder factory (:func:`node_main`); the node and the
recording tools never import each other.

Exit codes: 0 done; 2 bad input (one line naming the file, field and value); 3 a model fault
(what was computed up to the last good state is still written); 4 an output could not be
written (a full disk): the simulation and the other outputs still finished; 130 interrupted.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
from contextlib import ExitStack
from pathlib import Path
from typing import Any

from crane_dynamics import __version__, package_data, table
from crane_dynamics.errors import ConfigError, CraneError, CraneFault
from crane_dynamics.model.compiled import load_crane
from crane_dynamics.model.kernel_cache import announce_compiling
from crane_dynamics.outputs import check_output, temporary_sibling
from crane_dynamics.scenario import SummaryBuilder, load_scenario, run_scenario

EXIT_BAD_INPUT, EXIT_FAULT, EXIT_OUTPUT_FAILED, EXIT_INTERRUPTED = 2, 3, 4, 130


class _CsvOutput:
    """The state table, written to a temporary name and renamed when the run ends; a write
    failure (full disk) stops the table, not the run."""

    def __init__(self, path: Path, columns: list[str]):
        self.path = path
        self.error: str | None = None
        self._temp = temporary_sibling(path)
        self._handle = open(self._temp, "w", newline="", encoding="utf-8")  # noqa: SIM115
        self._writer = csv.writer(self._handle)
        self._write(columns)

    def _write(self, row: list[str]) -> None:
        if self.error is not None:
            return
        try:
            self._writer.writerow(row)
        except OSError as exc:
            self.error = f"{self.path}: cannot write ({exc.strerror or exc})"

    def add(self, values: Any) -> None:
        self._write([f"{v:.9g}" for v in values])

    def close(self) -> None:
        try:
            self._handle.close()
            if self.error is None:
                os.replace(self._temp, self.path)
        except OSError as exc:
            self.error = self.error or f"{self.path}: cannot write ({exc.strerror or exc})"
        if self.error is not None and self._temp.exists():
            self._temp.unlink()


def _simulate(args: argparse.Namespace) -> int:
    announce_compiling()  # loading the crane checks its geometry with the kernels
    scenario = load_scenario(args.scenario, crane_override=args.config)
    crane = load_crane(scenario.crane_path)
    inputs = [scenario.path or args.scenario, scenario.crane_path]
    csv_path = (
        (Path("out") / f"{scenario.name}.csv")
        if args.csv is None
        else (Path(args.csv) if args.csv else None)
    )
    if csv_path is not None:
        csv_path = check_output(csv_path, "--csv", inputs)
    out_path = check_output(args.out, "--out", inputs) if args.out else None
    if csv_path is not None and out_path is not None and csv_path.resolve() == out_path.resolve():
        raise ConfigError("--out", str(args.out), "is the same file as --csv")
    builder = SummaryBuilder()
    steps = scenario.steps
    print(
        f"simulating {scenario.name} on {crane.name}: {scenario.duration:.1f} s in "
        f"{steps} steps of {scenario.step:g} s ({scenario.mode})",
        file=sys.stderr,
    )
    fault: CraneFault | None = None
    output_errors: list[str] = []
    stop_states: list[Any] = []  # the output states, for the emergency stop's summary
    with ExitStack() as stack:
        table_out = None
        if csv_path is not None:
            try:
                csv_path.parent.mkdir(parents=True, exist_ok=True)
                table_out = _CsvOutput(csv_path, table.columns(crane))
            except OSError as exc:
                raise ConfigError(
                    "--csv", str(csv_path), f"cannot be written ({exc.strerror or exc})"
                ) from None
            stack.callback(table_out.close)
        recording = _Recording(out_path, scenario, crane) if out_path is not None else None
        if recording is not None:
            stack.callback(recording.close)
        from tqdm import tqdm

        progress = stack.enter_context(
            tqdm(total=steps, unit="step", disable=args.quiet, file=sys.stderr, mininterval=0.5)
        )
        try:
            for record in run_scenario(scenario, crane):
                if recording is not None:
                    recording.add(record)
                if record.is_output:
                    builder.add(record.state)
                    if scenario.emergency_stop is not None:
                        stop_states.append(record.state)
                    if table_out is not None:
                        table_out.add(table.row(record.state))
                if record.input is not None:
                    progress.update(1)
        except CraneFault as exc:
            fault = exc
    if table_out is not None and table_out.error:
        output_errors.append(table_out.error)
    if recording is not None and recording.error:
        output_errors.append(recording.error)
    if not builder.empty:
        for line in builder.build().lines(crane):
            print(line)
        if scenario.emergency_stop is not None:
            _print_stop_summary(crane, scenario.emergency_stop, stop_states, scenario.step)
    if table_out is not None and not table_out.error:
        print(f"state table: {csv_path}")
    if recording is not None and not recording.error:
        print(f"recording: {out_path}")
    for line in output_errors:
        print(f"crane-dynamics: output failed: {line}", file=sys.stderr)
    if fault is not None:
        last = fault.last_good_state
        where = (
            f"stopped at t = {last.t:.3f} s"
            if last is not None and builder.empty is False
            else "at the start (start.hook_position "
            f"{list(scenario.hook_position) if scenario.hook_position else 'default'})"
        )
        print(f"crane-dynamics: fault ({fault.code}): {fault}; {where}", file=sys.stderr)
        return EXIT_FAULT
    return EXIT_OUTPUT_FAILED if output_errors else 0


def _print_stop_summary(crane: Any, stop_time: float, states: list[Any], step: float) -> None:
    """The emergency stop's lines (dynamic factor, lowest tension), as ``analyze`` gives them."""
    import numpy as np

    from crane_dynamics.scenario import stop_summary

    names = ("hook_position", "span_tensions", "span_starts", "span_ends")
    try:
        summary = stop_summary(
            crane,
            stop_time,
            np.array([s.t for s in states]),
            {name: np.array([getattr(s, name) for s in states]) for name in names},
            step=step,
        )
    except ValueError as exc:
        print(f"crane-dynamics: no emergency-stop summary: {exc}", file=sys.stderr)
        return
    if summary is not None:
        for line in summary.lines():
            print(line)


class _Recording:
    """``simulate --out``: the MCAP recording, to a temporary name renamed at the end. A
    failure (full disk) ends the recording with a line; the run goes on."""

    def __init__(self, path: Path, scenario: Any, crane: Any):
        from crane_dynamics.recording.scenario_recorder import open_scenario_recorder

        self.path = path
        self.error: str | None = None
        try:
            # As --csv: the folder is made if it does not exist.
            path.parent.mkdir(parents=True, exist_ok=True)
            self._temp = temporary_sibling(path)
        except OSError as exc:
            folder = path.parent
            raise ConfigError(
                "--out", str(path), f"cannot be written in {folder} ({exc.strerror or exc})"
            ) from None
        try:
            self._recorder: Any = open_scenario_recorder(
                self._temp, scenario, crane, file_name=path.name
            )
        except CraneError as exc:
            self._temp.unlink(missing_ok=True)
            raise ConfigError("--out", str(path), f"cannot be recorded ({_reason(exc)})") from None

    def add(self, record: Any) -> None:
        if self.error is not None:
            return
        try:
            self._recorder.record_step(record)
        except CraneError as exc:
            self.error = (
                f"{self.path}: recording stopped at t = {record.state.t:.3f} s ({_reason(exc)})"
            )

    def close(self) -> None:
        try:
            self._recorder.finish()
        except CraneError as exc:
            self.error = self.error or f"{self.path}: recording failed ({_reason(exc)})"
        if self.error is None:
            os.replace(self._temp, self.path)
        else:
            self._temp.unlink(missing_ok=True)


def _reason(exc: Exception) -> str:
    return str(getattr(exc, "reason", exc))


def _positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value > 0.0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number > 0")
    return value


def _non_negative_float(text: str) -> float:
    """argparse type: a finite number >= 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not (value >= 0.0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number >= 0")
    return value


def _urdf(args: argparse.Namespace) -> int:
    from crane_dynamics.interface import messages, urdf

    text = urdf.robot_description(
        load_crane(args.config),
        args.frame_id or messages.DEFAULT_TROLLEY_FRAME_ID,
        args.block_frame_id or messages.DEFAULT_BLOCK_FRAME_ID,
    )
    if args.output is None:
        sys.stdout.write(text)
        return 0
    output = Path(args.output)
    if output.resolve() == Path(args.config).resolve():
        raise ConfigError("--output", args.output, "is the crane config itself")
    try:
        output.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise ConfigError(
            "--output", args.output, f"cannot be written ({exc.strerror or exc})"
        ) from None
    print(f"robot description: {output}", file=sys.stderr)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="crane-dynamics",
        description="Hook-block dynamics of a polar crane, rope by rope and pulley by pulley.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    simulate = commands.add_parser(
        "simulate",
        help="run a scenario and print the lift summary",
        description="Run a scenario (crane, start pose, drive profile) and print the summary: "
        "lateral deviation per 10 m of lift against the 5 mm requirement, peak "
        "tensions and pulley speeds, rope-length error. The CSV columns are "
        "documented in crane_dynamics/table.py.",
    )
    simulate.add_argument(
        "scenario",
        nargs="?",
        default=str(package_data.config_file(package_data.DEFAULT_SCENARIO_FILE)),
        help="scenario YAML (default: the paper's lift)",
    )
    simulate.add_argument("--config", metavar="FILE", help="run on this crane file instead")
    simulate.add_argument(
        "--csv",
        metavar="FILE",
        help="the state table, one row per output step (default: "
        "out/<scenario name>.csv; '' for none)",
    )
    simulate.add_argument("--out", metavar="RUN.mcap", help="record the run as MCAP")
    simulate.add_argument("--quiet", action="store_true", help="no progress bar")
    simulate.set_defaults(func=_simulate)
    urdf = commands.add_parser(
        "urdf",
        help="write the crane's robot description (URDF)",
        description="Print the URDF of a crane file: the trolley with the drum and fixed "
        "pulleys, the block on a floating joint, one continuous joint per pulley "
        "named as on joint_states (see docs/ros.md).",
    )
    urdf.add_argument("config", help="crane YAML, e.g. config/polar_crane.yaml")
    urdf.add_argument(
        "--trolley-frame-id",
        "--frame-id",
        dest="frame_id",
        help="root link: the node's trolley_frame_id (default crane_trolley)",
    )
    urdf.add_argument(
        "--block-frame-id", help="block link: the node's block_frame_id (default hook_block)"
    )
    urdf.add_argument("-o", "--output", metavar="FILE", help="write here instead of stdout")
    urdf.set_defaults(func=_urdf)
    from crane_dynamics.modes_cli import add_command as add_modes_command

    add_modes_command(commands)
    from crane_dynamics.linearize_cli import add_command as add_linearize_command

    add_linearize_command(commands)
    from crane_dynamics.compile_cli import add_command as add_compile_command

    add_compile_command(commands)
    from crane_dynamics.recording.cli import add_commands

    add_commands(commands, positive=_positive_float, non_negative=_non_negative_float)
    from crane_dynamics.study.cli import add_command as add_study_command

    add_study_command(commands)
    return parser


def main(argv: list[str] | None = None) -> int:
    """``crane-dynamics``: see the module docstring for the exit codes."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CraneError as exc:
        print(f"crane-dynamics: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt:
        print("crane-dynamics: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED


def node_main(args: list[str] | None = None) -> int:
    """The ``crane_node`` executable: the node's entry point, given the recorder factory
    (so that the node records ``record_path`` without importing the recording tools)."""
    from crane_dynamics.node.crane_node import main as run_node
    from crane_dynamics.recording.recorder import open_recorder

    return run_node(args, recorder_factory=open_recorder)


if __name__ == "__main__":
    sys.exit(main())
