"""The typed interface between a run's owner (the node) and the recorder that writes it.

The node knows a recorder only through :class:`Recorder` and builds one through a
:data:`RecorderFactory` it is given, with a :class:`RecordingRequest`; it never imports the
recording tools (``crane_dynamics.recording.recorder.open_recorder`` is the factory the
``crane_node`` entry point passes). Every method may raise
:class:`~crane_dynamics.errors.RecordingError` once; afterwards it is a no-op.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from crane_dynamics.drive import DriveInput
from crane_dynamics.interface.qos import Qos
from crane_dynamics.model.config import Crane
from crane_dynamics.model.state import CraneState


@dataclass(frozen=True)
class SimulatorSetup:
    """How the Simulator was set up, so that a re-simulation sets it up alike.

    ``equilibrium`` is one of :data:`crane_dynamics.interface.format.EQUILIBRIUM_OPTIONS`: the
    static equilibrium at every step, only at recorded states, or never.
    """

    equilibrium: str = "every_step"
    drum_max_speed: float | None = None
    drum_max_acceleration: float | None = None


@dataclass(frozen=True)
class RecordingRequest:
    """Everything a recorder needs to open a run file."""

    path: str | Path
    crane: Crane
    config_text: str  # the crane config YAML, embedded verbatim
    run_info: Mapping[str, Any]  # the scenario or node parameters (YAML-able)
    drive: str  # crane_dynamics.drive.DRIVE_KINDS
    dt: float  # the model step each applied input stands for
    simulator: SimulatorSetup = field(default_factory=SimulatorSetup)
    frame_id: str | None = None
    block_frame: str | None = None
    trolley_frame: str | None = None
    bridge_frame: str | None = None  # the frame ids above and this one with their prefix
    frame_prefix: str = ""  # of the axle frames on /tf_static
    namespace: str = ""
    node_name: str = "crane_node"
    time_offset_ns: int = 0  # log time of t = 0
    background: bool = False  # write from a thread (the node)
    ordered: bool = False  # hold messages until release() and write them in log-time order


class Recorder(Protocol):
    """What the node calls on its recorder (``RunRecorder`` implements it)."""

    @property
    def path(self) -> Path: ...

    @property
    def error(self) -> Exception | None: ...

    @property
    def dropped(self) -> int: ...

    def record_command(self, stamp_ns: int, drum_speed: float) -> None: ...

    def record_applied(self, stamp_ns: int, drive_input: DriveInput) -> None: ...

    def record_state(
        self,
        state: CraneState,
        stamp_ns: int | None = None,
        published: Mapping[str, Any] | None = None,
    ) -> None: ...

    def record_message(
        self, topic: str, msg: Any, stamp_ns: int, qos: Qos | None = None
    ) -> None: ...

    def release(self, stamp_ns: int) -> None:
        """Nothing logged before ``stamp_ns`` will follow: the recorder may write it, in
        log-time order."""

    def record_event(self, stamp_ns: int, event: str, **data: Any) -> None: ...

    def record_reset(
        self,
        stamp_ns: int,
        hook_position: Sequence[float] | None = None,
        at_equilibrium: bool = False,
    ) -> None: ...

    def poll(self) -> None: ...

    def finish(self) -> None: ...


RecorderFactory = Callable[[RecordingRequest], Recorder]
