"""The run file's format constants: what a crane_dynamics MCAP file holds and under which names.

Both the recorder (writing) and the reader and re-simulation (reading) use these, so they never
drift apart; nothing here imports ROS. ``docs/recording.md`` describes the format.
"""

from __future__ import annotations

from pathlib import Path

from crane_dynamics.drive import EMERGENCY_STOP, RELEASE_BRAKE, DriveKind
from crane_dynamics.errors import ConfigError

# Format version of the ``crane_dynamics`` metadata record. 2: drive ``hook_height`` (was
# ``hoist_height``), simulator option ``equilibrium`` (was ``track_equilibrium``). 3: the
# trolley's and the bridge's applied speeds (APPLIED_TRAVEL_TOPIC), the brake events and the
# travel fields of the state; files of formats 1 and 2 read with the trolley and bridge at rest.
FORMAT_VERSION = "3"
METADATA_NAME = "crane_dynamics"

# MCAP ``ros2`` profile, as rosbag2 on Jazzy writes it.
PROFILE = "ros2"
ROS_DISTRO = "jazzy"
ROSBAG2_METADATA_VERSION = 9
SCHEMA_ENCODING = "ros2msg"
MESSAGE_ENCODING = "cdr"

# Topics the recorder adds to the node's own (``~`` is the node's private namespace).
STATE_TOPIC = "~/crane_state"
EVENTS_TOPIC = "~/events"
APPLIED_TOPICS = {
    DriveKind.DRUM_SPEED: "~/applied_drum_speed",
    DriveKind.HOOK_HEIGHT: "~/applied_hook_height",
}
HOOK_JOINT = "hoist"
# The trolley's (m/s) and the bridge's (rad/s) speed requests each model step used, whatever the
# drive: a JointState with the joints TROLLEY_JOINT and BRIDGE_JOINT (velocity only), written
# just before the step's drive input with the same stamp. Missing (formats 1, 2): both zero.
APPLIED_TRAVEL_TOPIC = "~/applied_travel_speed"
TROLLEY_JOINT = "trolley"
BRIDGE_JOINT = "bridge"
# Events (``~/events``) that change the model between steps, besides reset, load_mass and
# drum_limits: the hoist brake engaged (the emergency stop) and released; named as the drive's.
EMERGENCY_STOP_EVENT = EMERGENCY_STOP
RELEASE_BRAKE_EVENT = RELEASE_BRAKE
# Format 1 names, still read (its drive ``hoist_height``: crane_dynamics.drive.DRIVE_ALIASES).
LEGACY_APPLIED_TOPICS = {DriveKind.HOOK_HEIGHT: "~/applied_hoist_height"}

# When the recorded run computed the static equilibrium (simulator option ``equilibrium``).
EQUILIBRIUM_EVERY_STEP = "every_step"
EQUILIBRIUM_AT_RECORDED_STATES = "recorded_states"
EQUILIBRIUM_OFF = "off"
EQUILIBRIUM_OPTIONS = (EQUILIBRIUM_EVERY_STEP, EQUILIBRIUM_AT_RECORDED_STATES, EQUILIBRIUM_OFF)

# Attachments embedded so that the file alone reproduces the run.
CRANE_ATTACHMENT = "crane.yaml"
RUN_INFO_ATTACHMENT = "run_info.yaml"

# The cut-file repair tool that reading errors point to.
REPAIR_HINT = "crane-dynamics repair {path}"


def resolve_topic(name: str, namespace: str = "", node_name: str = "crane_node") -> str:
    """The fully qualified name of a relative, private (``~/``) or absolute topic name."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    if name.startswith("/"):
        return name
    if name.startswith("~/"):
        return f"{ns}/{node_name}/{name[2:]}"
    return f"{ns}/{name}"


def drive_name(raw: str) -> str:
    """The drive of a file's metadata as a :class:`~crane_dynamics.drive.DriveKind` (older
    formats' names read), or ``raw`` itself if it names none (for the caller to refuse)."""
    try:
        return DriveKind.parse(raw)
    except ConfigError:
        return raw


def model_source_hash() -> str:
    """SHA-256 over the model's source files (``crane_dynamics/model/*.py``), so that a
    re-simulation can tell whether it runs the code that made the recording."""
    import hashlib

    root = Path(__file__).resolve().parents[1] / "model"
    digest = hashlib.sha256()
    try:
        sources = sorted(root.glob("*.py"))
        for path in sources:
            digest.update(path.name.encode())
            digest.update(b"\0")
            digest.update(path.read_bytes())
            digest.update(b"\0")
    except OSError:
        return ""  # sources not readable (e.g. a zipped install): unknown
    return digest.hexdigest() if sources else ""
