"""The node's ROS parameters: declarations (descriptions, ranges), reading, validation.

This module owns the parameter table of ``crane_node``, the resolution of the default crane
config, and every check made on a parameter value, at start (:func:`declare_and_read`) and at
run time (:func:`check_runtime_update`). A wrong value becomes a
:class:`~crane_dynamics.errors.ConfigError`: one line naming the parameter and its value.

Parameters that depend on the crane (``load_mass``, ``drum_max_speed``,
``drum_max_acceleration``) default to the crane config's values, so ``ros2 param get`` always
shows the value in force.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.node import Node

from crane_dynamics import package_data
from crane_dynamics.errors import ConfigError
from crane_dynamics.interface.tf import frame_prefix_for_namespace
from crane_dynamics.model.compiled import load_crane
from crane_dynamics.model.config import Crane, with_load_mass

SOURCE = None  # a parameter error names the parameter alone: "publish_rate = 50: ..."

# Parameters that a set-parameters request may change while the node runs.
RUNTIME_PARAMETERS = ("load_mass", "drum_max_speed", "drum_max_acceleration", "command_timeout")


@dataclass(frozen=True)
class NodeSettings:
    """The validated parameter values (SI units)."""

    crane_config: str
    publish_rate: float
    internal_step: float
    start_position: tuple[float, float, float]
    start_at_equilibrium: bool
    track_equilibrium: bool
    load_mass: float
    drum_max_speed: float
    drum_max_acceleration: float
    command_timeout: float
    frame_id: str
    block_frame_id: str
    trolley_frame_id: str
    bridge_frame_id: str
    frame_prefix: str
    record_path: str
    publish_clock: bool
    real_time_factor: float
    marker_rate: float
    diagnostics_rate: float
    thread_priority: int

    @property
    def steps_per_publish(self) -> int:
        """Internal steps per publish period (validated to be a whole number)."""
        return int(round(1.0 / (self.publish_rate * self.internal_step)))

    @property
    def step_ns(self) -> int:
        """The internal step in integer nanoseconds: simulation time is counted in these."""
        return int(round(self.internal_step * 1e9))


@dataclass(frozen=True)
class _Spec:
    name: str
    default: Any
    description: str
    low: float | None = None
    high: float | None = None
    read_only: bool = True
    constraints: str = ""

    def descriptor(self) -> ParameterDescriptor:
        descriptor = ParameterDescriptor(
            name=self.name,
            description=self.description,
            read_only=self.read_only,
            additional_constraints=self.constraints,
        )
        if (
            self.low is not None
            and isinstance(self.default, int)
            and not isinstance(self.default, bool)
        ):
            descriptor.integer_range = [
                IntegerRange(from_value=int(self.low), to_value=int(self.high or self.low), step=1)
            ]
        elif self.low is not None:
            descriptor.floating_point_range = [
                FloatingPointRange(
                    from_value=float(self.low),
                    to_value=float(self.high if self.high is not None else self.low),
                    step=0.0,
                )
            ]
        return descriptor


# Declared before the crane is loaded.
_CRANE_SPEC = _Spec(
    "crane_config",
    "",
    "Crane description YAML. Empty: the installed "
    f"share/{package_data.PACKAGE}/config/{package_data.DEFAULT_CRANE_FILE}. "
    "A relative path that does not exist is looked up in the package's "
    "config directory.",
)

# The rest; None defaults are filled from the crane.
_SPECS = (
    _Spec("publish_rate", 50.0, "State publish rate (Hz of simulation time).", 1.0, 1000.0),
    _Spec(
        "internal_step",
        0.02,
        "Fixed model step (s). The publish period must be a whole number of steps.",
        0.0005,
        0.1,
    ),
    _Spec(
        "start_position",
        None,
        "Hook block centroid at start and after reset, [x, y, z] in "
        "the trolley frame (the crane config's; m). Default: the crane config's "
        "block.start_position.",
        constraints="3 floating-point numbers",
    ),
    _Spec(
        "start_at_equilibrium",
        False,
        "Start (and reset) at rest at the static equilibrium "
        "below the start position, instead of at the start position.",
    ),
    _Spec(
        "track_equilibrium",
        True,
        "Compute the static equilibrium every step (static_pose). "
        "Off: static_pose is not published.",
    ),
    _Spec(
        "load_mass",
        None,
        "Load mass (kg). Default: the crane config's load.mass. Settable at "
        "run time (a load picked up or set down).",
        0.0,
        1.0e7,
        read_only=False,
    ),
    _Spec(
        "drum_max_speed",
        None,
        "Drum speed limit (rad/s); commands beyond it are clamped. "
        "Default: the crane config's drum.max_speed.",
        1e-6,
        100.0,
        read_only=False,
    ),
    _Spec(
        "drum_max_acceleration",
        None,
        "Drum acceleration limit (rad/s^2). Default: the crane config's drum.max_acceleration.",
        1e-6,
        100.0,
        read_only=False,
    ),
    _Spec(
        "command_timeout",
        0.5,
        "A command older than this (s of simulation time) is stale: "
        "the drum (trolley, bridge) ramps to a stop and diagnostics WARN.",
        0.01,
        3600.0,
        read_only=False,
    ),
    _Spec(
        "frame_id",
        "world",
        "World frame of poses, twists and markers (REP 103): the "
        "containment's, origin on its vertical axis, z up.",
    ),
    _Spec("block_frame_id", "hook_block", "Frame of the hook block; hook_pose is its pose."),
    _Spec(
        "trolley_frame_id",
        "crane_trolley",
        "Frame of the trolley (the crane file's frame, "
        "carrying the drum and the fixed pulleys); hook_pose_trolley is in it.",
    ),
    _Spec(
        "bridge_frame_id",
        "crane_bridge",
        "Frame of the bridge (turned by the slewing angle "
        "about the world's z; the trolley runs along its x).",
    ),
    _Spec(
        "frame_prefix",
        None,
        "Prepended to every frame id (messages, TF, odometry), e.g. "
        "'crane1/'. Default: the node's namespace and a '/' (none in the root namespace).",
    ),
    _Spec("record_path", "", "Record the run to this MCAP file. Empty: no recording."),
    _Spec(
        "publish_clock", False, "Publish /clock from the simulation and run at real_time_factor."
    ),
    _Spec(
        "real_time_factor",
        1.0,
        "Simulated seconds per wall-clock second (needs publish_clock unless 1).",
        0.01,
        100.0,
    ),
    _Spec(
        "marker_rate",
        10.0,
        "Markers publish rate (Hz of simulation time); 0 disables. "
        "Rounded to a whole number of publish periods.",
        0.0,
        1000.0,
    ),
    _Spec("diagnostics_rate", 1.0, "/diagnostics publish rate (Hz of wall time).", 0.1, 100.0),
    _Spec(
        "thread_priority",
        0,
        "Real-time priority (SCHED_FIFO, 1-99) of the thread that "
        "steps the model and publishes, so that other processes on its cores cannot delay "
        "the tick; 0: normal scheduling. Needs the permission (root, CAP_SYS_NICE or an "
        "rtprio limit): without it the node warns and runs at normal priority.",
        0,
        99,
    ),
)


def resolve_crane_config(value: str) -> Path:
    """The crane config file for the ``crane_config`` parameter value."""
    config_dir = package_data.config_dir()
    if not value:
        if config_dir is None or not (config_dir / package_data.DEFAULT_CRANE_FILE).is_file():
            raise ConfigError(
                "crane_config",
                value,
                f"no installed {package_data.DEFAULT_CRANE_FILE} found; give a path",
                SOURCE,
            )
        return config_dir / package_data.DEFAULT_CRANE_FILE
    path = Path(value).expanduser()
    if (
        not path.is_absolute()
        and not path.exists()
        and config_dir is not None
        and (config_dir / path).is_file()
    ):
        return config_dir / path
    return path


def _declare(node: Node, spec: _Spec, default: Any) -> Any:
    """Declare one parameter and return its value; rclpy's refusal becomes a ConfigError."""
    try:
        return node.declare_parameter(spec.name, default, spec.descriptor()).value
    except ParameterException as exc:
        # rclpy keeps the params-file value only in a private table; use it, when there,
        # to name the offending value (the exception text names it too, less readably).
        override = getattr(node, "_parameter_overrides", {}).get(spec.name)
        value = override.value if override is not None else None
        reason = str(exc).split(": " + spec.name)[0]
        if "expecting type 'DOUBLE'" in reason and isinstance(value, int):
            reason = f"must be a floating-point number (write {float(value)!r})"
        elif "expecting type" in reason:
            expected = reason.rsplit("expecting type", 1)[1].strip(" '")
            reason = f"must be of type {expected.lower()}"
        elif "out of range" in reason:
            reason = f"must be in [{spec.low:g}, {spec.high:g}]"
        raise ConfigError(spec.name, value, reason, SOURCE) from None


def declare_and_read(node: Node) -> tuple[NodeSettings, Crane]:
    """Declare every parameter on ``node``, load the crane, validate, return both.

    Raises ConfigError (one line) for a wrong parameter or crane config.
    """
    crane_value = _declare(node, _CRANE_SPEC, _CRANE_SPEC.default)
    crane_path = resolve_crane_config(crane_value)
    try:
        crane = load_crane(crane_path)
    except ConfigError as exc:
        if exc.field != "config":
            raise
        raise ConfigError("crane_config", str(crane_path), exc.reason, SOURCE) from None
    crane_defaults = {
        "load_mass": crane.load.mass,
        "drum_max_speed": crane.drum.max_speed,
        "drum_max_acceleration": crane.drum.max_acceleration,
        "start_position": [float(v) for v in crane.block.start_position],
        "frame_prefix": frame_prefix_for_namespace(node.get_namespace()),
    }
    values = {
        spec.name: _declare(node, spec, crane_defaults.get(spec.name, spec.default))
        for spec in _SPECS
    }

    start = list(values["start_position"])
    if len(start) == 3 and all(math.isfinite(v) for v in start):
        start_position = (start[0], start[1], start[2])
    else:
        raise ConfigError(
            "start_position", values["start_position"], "must be 3 finite numbers [x, y, z]", SOURCE
        )

    settings = NodeSettings(
        crane_config=str(crane_path),
        start_position=start_position,
        **{k: v for k, v in values.items() if k != "start_position"},
    )
    _check_timing(settings)
    crane = with_load_mass(crane, settings.load_mass)
    if (
        settings.drum_max_speed > crane.drum.max_speed
        or settings.drum_max_acceleration > crane.drum.max_acceleration
    ):
        # Allowed (a faster drive), but worth knowing: the crane file states the real drum.
        node.get_logger().warn(
            "drum limits above the crane config's drum.max_speed/"
            "max_acceleration: using the parameters"
        )
    names = ("frame_id", "bridge_frame_id", "trolley_frame_id", "block_frame_id")
    for name in names:
        if not getattr(settings, name):
            raise ConfigError(name, "", "must not be empty", SOURCE)
    for index, name in enumerate(names):
        for other in names[index + 1 :]:
            if getattr(settings, name) == getattr(settings, other):
                raise ConfigError(
                    other,
                    getattr(settings, other),
                    f"must differ from {name} (one TF frame cannot have two parents)",
                    SOURCE,
                )
    if settings.frame_prefix.startswith("/"):
        raise ConfigError(
            "frame_prefix",
            settings.frame_prefix,
            "must not start with '/' (TF frame ids are relative)",
            SOURCE,
        )
    return settings, crane


def _check_timing(settings: NodeSettings) -> None:
    period = 1.0 / settings.publish_rate
    ratio = period / settings.internal_step
    if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-6 * ratio:
        raise ConfigError(
            "internal_step",
            settings.internal_step,
            f"the publish period 1/publish_rate = {period:g} s must be a whole "
            "number of internal steps",
            SOURCE,
        )
    if settings.real_time_factor != 1.0 and not settings.publish_clock:
        raise ConfigError(
            "real_time_factor",
            settings.real_time_factor,
            "needs publish_clock: true (without /clock, stamps would run ahead of the wall clock)",
            SOURCE,
        )


def check_runtime_update(name: str, value: Any, crane: Crane) -> str | None:
    """Why a run-time change of ``name`` to ``value`` is refused, or None if it is fine.

    rclpy has already checked the type, the range and read-only before this is called.
    """
    if name not in RUNTIME_PARAMETERS:
        return f"{name} cannot be changed while the node runs (restart the node)"
    if name == "load_mass":
        try:
            with_load_mass(crane, value)
        except ConfigError as exc:
            return str(exc)
    elif not (isinstance(value, float) and math.isfinite(value) and value > 0.0):
        return f"{name} = {value!r}: must be a finite number > 0"
    return None


def specs() -> tuple[_Spec, ...]:
    """The parameter table, for the docs and tests."""
    return (_CRANE_SPEC, *_SPECS)
