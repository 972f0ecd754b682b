"""The recording tools' subcommands of ``crane-dynamics``: ``replay``, ``resimulate``, ``analyze``,
``repair``.

``crane_dynamics.cli`` calls :func:`add_commands` with its subparsers; each subcommand sets
``func(args) -> exit code``. Errors raise :class:`RecordingError` (a CraneError), which the main
command prints as one line with exit code 2. Every subcommand refuses an input that is no
regular file (a FIFO would block the read) before opening it.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from crane_dynamics.model.kernel_cache import announce_compiling

# replay --rate: the slowest replay, 1000 times slower than recorded (a second of the file in
# about 17 minutes); below it a replay is a typo, not a use (1e-9 would never end).
MIN_REPLAY_RATE = 1e-3


def _replay_rate(positive: Callable[[str], float]) -> Callable[[str], float]:
    def parse(text: str) -> float:
        value = positive(text)
        if value < MIN_REPLAY_RATE:
            raise argparse.ArgumentTypeError(f"{text!r}: must be at least {MIN_REPLAY_RATE:g}")
        return value

    return parse


def _node_name(text: str) -> str:
    """argparse type: a valid ROS node name (letters, digits, underscores; not a digit first)."""
    if (
        not text
        or not (text[0].isalpha() or text[0] == "_")
        or not all(c.isascii() and (c.isalnum() or c == "_") for c in text)
    ):
        raise argparse.ArgumentTypeError(
            f"{text!r}: a node name has only letters, digits and underscores, "
            "and does not start with a digit"
        )
    return text


def _input_file(path: str) -> str:
    """``path`` unless it is a special file (a FIFO, a device, a socket), which is refused
    before it is opened: reading one blocks or never ends. A missing file or a directory is
    left to the reader, which names it."""
    import os
    import stat

    from crane_dynamics.errors import RecordingError

    try:
        mode = os.stat(path).st_mode
    except OSError:
        return path
    if stat.S_ISREG(mode) or stat.S_ISDIR(mode):
        return path
    kind = "a FIFO" if stat.S_ISFIFO(mode) else "a device or socket"
    raise RecordingError(path, f"is {kind}, not a run file")


def add_commands(
    subparsers: Any,
    positive: Callable[[str], float] = float,
    non_negative: Callable[[str], float] = float,
) -> None:
    """Register ``replay``, ``resimulate`` and ``analyze`` on an argparse subparsers object;
    ``positive`` and ``non_negative`` are the argparse types of such numbers."""
    replay = subparsers.add_parser(
        "replay",
        help="republish a recorded run's topics with their timing",
        description="Republish the topics of a run file with the recorded timing, as "
        "`ros2 bag play` would (no rosbag2 needed). Ctrl-C stops.",
    )
    replay.add_argument("file", help="run file (.mcap)")
    replay.add_argument(
        "--rate",
        type=_replay_rate(positive),
        default=1.0,
        help=f"time factor, at least {MIN_REPLAY_RATE:g} (default 1.0)",
    )
    replay.add_argument("--loop", action="store_true", help="start again at the end")
    replay.add_argument("--topics", nargs="+", metavar="TOPIC", help="only these topics")
    replay.add_argument(
        "--start-offset",
        type=non_negative,
        default=0.0,
        metavar="S",
        help="skip the first S seconds",
    )
    replay.add_argument(
        "--delay",
        type=non_negative,
        default=0.0,
        metavar="S",
        help="wait S seconds after creating the publishers (discovery)",
    )
    replay.add_argument(
        "--clock",
        type=non_negative,
        default=0.0,
        metavar="HZ",
        help="also publish /clock (the recorded time) at up to HZ, for nodes "
        "with use_sim_time (like ros2 bag play --clock)",
    )
    replay.add_argument(
        "--node-name", type=_node_name, default="crane_replay", help="the replay node's name"
    )
    replay.set_defaults(func=_replay)

    resim = subparsers.add_parser(
        "resimulate",
        help="re-run a recording's inputs and compare with its states",
        description="Rebuild the model from the crane config embedded in a run file, feed it "
        "the recorded inputs at their recorded times and report the largest "
        "difference from the recorded states (zero for the same version).",
    )
    resim.add_argument("file", help="run file (.mcap)")
    resim.add_argument(
        "--tolerance",
        type=non_negative,
        default=0.0,
        help="exit 1 if the difference exceeds this (default 0: exact)",
    )
    resim.add_argument("--quiet", action="store_true", help="no progress bar")
    resim.set_defaults(func=_resimulate)

    analyze = subparsers.add_parser(
        "analyze",
        help="plot a run (the paper's Figs. 12-19), export CSV, print the summary",
        description="Write PNG plots like the paper's Figs. 12-19, a CSV of every recorded "
        "state and the lift summary (lateral deviation per 10 m of lift against "
        "the 5 mm requirement) into --out.",
    )
    analyze.add_argument("file", help="run file (.mcap)")
    analyze.add_argument("--out", required=True, metavar="DIR", help="output directory")
    analyze.add_argument(
        "--pulley", help="pulley for the slack/tight angle plots (default: the equaliser pulley)"
    )
    analyze.add_argument("--equaliser", help="equaliser pulley id (default: detected)")
    analyze.add_argument("--no-csv", action="store_true", help="skip the CSV export")
    analyze.add_argument("--quiet", action="store_true", help="no progress bar")
    analyze.set_defaults(func=_analyze)

    repair = subparsers.add_parser(
        "repair",
        help="rewrite a recording cut by a crash into a complete MCAP file",
        description="Read every complete record of a run file that was never finished (the "
        "process was killed) and write them into a complete MCAP file: indexes, "
        "summary, statistics, footer and the rosbag2 metadata, so that rosbag2, "
        "rosbags, mcap_ros2 and Foxglove open it. The input is not changed.",
    )
    repair.add_argument("file", help="the cut run file (.mcap)")
    repair.add_argument(
        "output",
        nargs="?",
        help="the repaired file (default: FILE.repaired.mcap beside it; must not exist)",
    )
    repair.set_defaults(func=_repair)


def _replay(args: argparse.Namespace) -> int:
    from crane_dynamics.recording.errors import RecordingError
    from crane_dynamics.recording.reader import scan_file

    # A damaged or foreign file is refused before rclpy starts.
    scan = scan_file(_input_file(args.file))
    if scan.profile != "ros2":
        raise RecordingError(
            args.file,
            f"is not a ROS 2 recording (MCAP profile {scan.profile!r}): nothing to replay",
        )
    if scan.truncated is not None:
        raise RecordingError(
            args.file, f"is cut short ({scan.truncated}): `crane-dynamics repair` mends it"
        )
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    from crane_dynamics.recording.replay import replay
    from crane_dynamics.recording.signals import StopRequest

    context = Context()
    rclpy.init(context=context, signal_handler_options=SignalHandlerOptions.NO)
    try:
        with StopRequest() as stop:
            node = Node(args.node_name, context=context)
            try:
                print(
                    f"replaying {args.file} at rate {args.rate:g}"
                    + (" (looping)" if args.loop else "")
                    + "; Ctrl-C stops",
                    file=sys.stderr,
                )
                stats = replay(
                    args.file,
                    node,
                    rate=args.rate,
                    loop=args.loop,
                    topics=args.topics,
                    start_offset=args.start_offset,
                    delay=args.delay,
                    clock_rate=args.clock,
                    should_stop=lambda: stop.requested,
                    sleep=stop.wait,
                )
            finally:
                node.destroy_node()
    finally:
        rclpy.utilities.try_shutdown(context=context)
    print(
        f"published {stats.total} messages on {len(stats.published)} topics in "
        f"{stats.wall_s:.1f} s ({stats.loops} loop(s))" + (", stopped" if stats.stopped else "")
    )
    return 0


def _resimulate(args: argparse.Namespace) -> int:
    from crane_dynamics.recording.resimulate import resimulate

    announce_compiling()
    result = resimulate(_input_file(args.file), progress=not args.quiet)
    print(result.report())
    return 0 if result.max_difference <= args.tolerance and result.states_compared else 1


def _repair(args: argparse.Namespace) -> int:
    from crane_dynamics.recording.repair import repair

    report = repair(_input_file(args.file), args.output)
    for line in report.lines():
        print(line)
    return 0


def _analyze(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from crane_dynamics.outputs import check_output
    from crane_dynamics.recording.analysis import analyze, written_files

    _input_file(args.file)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise_bad_output(out)
    check_output(out / "states.csv", "--out", [args.file])
    announce_compiling()  # the analysis solves the static path
    with tqdm(
        total=written_files(not args.no_csv),
        unit="file",
        desc="writing",
        disable=args.quiet,
        file=sys.stderr,
        leave=False,
    ) as bar:
        report = analyze(
            args.file,
            out,
            pulley=args.pulley,
            equaliser=args.equaliser,
            csv=not args.no_csv,
            progress=not args.quiet,
            on_file=lambda _: None if bar.update(1) else None,
        )
    for line in report.lines:
        print(line)
    for path in report.files:
        print(f"wrote {path}")
    return 0


def raise_bad_output(out: Path) -> None:
    from crane_dynamics.errors import ConfigError

    raise ConfigError("--out", str(out), "is a file, not a directory")
