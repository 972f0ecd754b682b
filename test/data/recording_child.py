"""A recording process for the crash tests: records the example crane at 50 Hz of wall time.

Usage: recording_child.py OUT.mcap [max_seconds] [background]. With ``background`` it records
like the node (RunRecorder(background=True)). After every recorded state it prints
``wrote <messages written so far> <states recorded so far> <time.monotonic()>`` (flushed), so
the test knows what the file should hold and when (the monotonic clock is system-wide). In
background mode the message count is the writer thread's, the state count the submitted one.
SIGINT/SIGTERM stop it cleanly (StopRequest); SIGKILL leaves the file unfinished.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import crane_dynamics as cd
from crane_dynamics.recording.recorder import RunRecorder
from crane_dynamics.recording.signals import StopRequest

CONFIG = Path(__file__).resolve().parents[2] / "config" / "polar_crane.yaml"
PERIOD = 0.02


def main() -> int:
    out = Path(sys.argv[1])
    limit = float(sys.argv[2]) if len(sys.argv) > 2 else 60.0
    background = len(sys.argv) > 3 and sys.argv[3] == "background"
    crane = cd.load_crane(CONFIG)
    sim = cd.Simulator(crane)
    with (
        StopRequest() as stop,
        RunRecorder(
            out, crane, CONFIG.read_text(), {"child": True}, dt=PERIOD, background=background
        ) as rec,
    ):
        state = sim.reset(at_equilibrium=True)
        rec.record_reset(0, None, True)
        rec.record_state(state)
        start = time.monotonic()
        k = 0
        while not stop.requested and time.monotonic() - start < limit:
            rec.record_applied(rec.stamp_ns(k * PERIOD), 0.3)
            state = sim.step(0.3, PERIOD)
            k += 1
            rec.record_state(state)
            print(f"wrote {rec.message_count} {k + 1} {time.monotonic():.6f}", flush=True)
            # Pace to real time (the node's timer does this in a real run).
            stop.wait(max(0.0, start + k * PERIOD - time.monotonic()))
    print(f"finished {rec.message_count}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
