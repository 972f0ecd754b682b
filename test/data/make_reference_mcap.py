"""Regenerate test/data/reference_run.mcap: 0.4 s of the example crane driven at 0.5 rad/s.

Run from the repository root with the project venv:

    .venv/bin/python test/data/make_reference_mcap.py

The file is committed; test_recording_reference.py reads it with exact counts. Regenerate it
(and update the counts there) only when the recording format changes on purpose.
"""

from __future__ import annotations

import sys
from pathlib import Path

from diagnostic_msgs.msg import DiagnosticStatus

import crane_dynamics as cd
from crane_dynamics.interface.messages import diagnostic_array, diagnostic_status, stamp_from_ns
from crane_dynamics.recording.recorder import RunRecorder

HERE = Path(__file__).resolve().parent
CONFIG = HERE.parents[1] / "config" / "polar_crane.yaml"
OUT = HERE / "reference_run.mcap"
DT = 0.02
STEPS = 20
COMMAND = 0.5


def main() -> int:
    crane = cd.load_crane(CONFIG)
    sim = cd.Simulator(crane)
    with RunRecorder(
        OUT,
        crane,
        CONFIG.read_text(),
        {"purpose": "reference file", "steps": STEPS, "command": COMMAND},
        dt=DT,
        simulator={"track_equilibrium": True},
    ) as rec:
        state = sim.reset()
        rec.record_reset(0)
        rec.record_state(state)
        for k in range(STEPS):
            stamp = rec.stamp_ns(k * DT)
            rec.record_command(stamp, COMMAND)
            rec.record_applied(stamp, COMMAND)
            state = sim.step(COMMAND, DT)
            rec.record_state(state)
            if (k + 1) % 10 == 0:
                now = rec.stamp_ns((k + 1) * DT)
                rec.record_message(
                    "/diagnostics",
                    diagnostic_array(
                        stamp_from_ns(now),
                        [
                            diagnostic_status(
                                DiagnosticStatus.OK,
                                "crane_node: model",
                                "running",
                                crane.name,
                                {"t": state.t},
                            )
                        ],
                    ),
                    now,
                )
    print(f"wrote {OUT} ({OUT.stat().st_size} bytes, {rec.message_count} messages)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
