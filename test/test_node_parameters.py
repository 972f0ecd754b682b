"""crane_node's parameters: declarations, the params file, start-up refusals, run-time changes.

Nodes are created in a private context and never spun here: declaring and validating
parameters happens in the constructor.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from crane_dynamics.errors import ConfigError
from crane_dynamics.node import parameters
from crane_dynamics.node.crane_node import CraneNode

pytestmark = pytest.mark.ros


def make_node(context, overrides=(), cli_args=None, namespace=None):
    return CraneNode(
        context=context,
        namespace=namespace,
        cli_args=cli_args,
        parameter_overrides=[Parameter(k, value=v) for k, v in overrides],
    )


def test_params_file_declares_only_known_parameters(ros_context, repo_root):
    path = repo_root / "config" / "crane_node.yaml"
    node = make_node(ros_context, cli_args=["--ros-args", "--params-file", str(path)])
    try:
        in_file = yaml.safe_load(path.read_text())["/**"]["ros__parameters"]
        declared = set(node._parameters)
        assert set(in_file) <= declared, set(in_file) - declared
        for name, value in in_file.items():
            assert node.get_parameter(name).value == value
    finally:
        node.destroy_node()


def test_parameters_have_descriptions_ranges_and_crane_defaults(ros_context, example_crane):
    node = make_node(ros_context)
    try:
        for spec in parameters.specs():
            (descriptor,) = node.describe_parameters([spec.name])
            assert descriptor.description, spec.name
            assert descriptor.read_only == (spec.name not in parameters.RUNTIME_PARAMETERS)
        (rate,) = node.describe_parameters(["publish_rate"])
        assert rate.type == ParameterType.PARAMETER_DOUBLE
        assert (rate.floating_point_range[0].from_value, rate.floating_point_range[0].to_value) == (
            1.0,
            1000.0,
        )
        # An integer parameter gets an integer range (SCHED_FIFO's priorities), not a float one.
        (priority,) = node.describe_parameters(["thread_priority"])
        assert priority.type == ParameterType.PARAMETER_INTEGER
        assert (priority.integer_range[0].from_value, priority.integer_range[0].to_value) == (
            0,
            99,
        ) and not priority.floating_point_range
        assert node.settings.thread_priority == 0
        # Crane-dependent defaults show the crane file's values, so `param get` is truthful.
        assert node.get_parameter("load_mass").value == example_crane.load.mass
        assert node.get_parameter("drum_max_speed").value == example_crane.drum.max_speed
        assert node.settings.start_position == example_crane.block.start_position
        assert Path(node.settings.crane_config).name == "polar_crane.yaml"
        assert Path(node.settings.crane_config).is_file()
    finally:
        node.destroy_node()


@pytest.mark.parametrize(
    "overrides, field, fragment",
    [
        ([("publish_rate", 50)], "publish_rate", "write 50.0"),
        ([("publish_rate", 5000.0)], "publish_rate", "[1, 1000]"),
        ([("internal_step", 0.015)], "internal_step", "whole number"),
        ([("real_time_factor", 10.0)], "real_time_factor", "publish_clock"),
        ([("start_position", [0.0, 1.0])], "start_position", "3 finite numbers"),
        ([("crane_config", "/nonexistent/crane.yaml")], "crane_config", "cannot be read"),
        ([("load_mass", -5.0)], "load_mass", "[0, 1e+07]"),
        ([("frame_id", "")], "frame_id", "must not be empty"),
        ([("trolley_frame_id", "")], "trolley_frame_id", "must not be empty"),
        ([("trolley_frame_id", "world")], "trolley_frame_id", "must differ from frame_id"),
        ([("bridge_frame_id", "hook_block")], "block_frame_id", "must differ from bridge_frame_id"),
        ([("start_position", [0.0, 0.0, 5.0])], "start_position", "cannot start there"),
        ([("thread_priority", 120)], "thread_priority", "[0, 99]"),
        ([("thread_priority", 50.0)], "thread_priority", "must be of type integer"),
    ],
)
def test_bad_values_are_refused_with_the_field_and_value(ros_context, overrides, field, fragment):
    with pytest.raises(ConfigError) as info:
        make_node(ros_context, overrides)
    message = str(info.value)
    assert info.value.field == field
    assert fragment in message and "\n" not in message


def test_bad_crane_config_names_the_crane_field(ros_context, tmp_path, repo_root):
    text = (repo_root / "config" / "polar_crane.yaml").read_text()
    bad = tmp_path / "bad_crane.yaml"
    bad.write_text(text.replace("pitch_radius: 0.65", "pitch_radius: -0.65"))
    with pytest.raises(ConfigError) as info:
        make_node(ros_context, [("crane_config", str(bad))])
    assert info.value.field == "drum.pitch_radius" and info.value.value == -0.65


def test_crane_config_that_is_not_utf8_or_is_a_bomb_is_one_line(ros_context, tmp_path, repo_root):
    text = (repo_root / "config" / "polar_crane.yaml").read_text()
    latin = tmp_path / "latin.yaml"
    latin.write_bytes((text + "\n# caf\xe9\n").encode("latin-1"))
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text("a: &a [1, 2]\nb: [*a, *a]\n" + text)
    for path, fragment in ((latin, "not UTF-8"), (bomb, "aliases")):
        with pytest.raises(ConfigError) as info:
            make_node(ros_context, [("crane_config", str(path))])
        assert fragment in str(info.value) and str(path) in str(info.value)
        assert "\n" not in str(info.value)


def test_relative_crane_config_is_found_in_the_package_config_dir(ros_context):
    node = make_node(ros_context, [("crane_config", "polar_crane.yaml")])
    try:
        assert Path(node.settings.crane_config).is_absolute()
    finally:
        node.destroy_node()


def test_runtime_changes_are_validated_with_a_reason(ros_context):
    node = make_node(ros_context)
    try:
        (result,) = node.set_parameters([Parameter("load_mass", value=-1.0)])
        assert not result.successful and "load_mass" in result.reason
        (result,) = node.set_parameters([Parameter("publish_rate", value=10.0)])
        assert not result.successful and "read-only" in result.reason.lower()
        (result,) = node.set_parameters([Parameter("use_sim_time", value=True)])
        assert not result.successful and "restart" in result.reason
        (result,) = node.set_parameters([Parameter("load_mass", value="heavy")])
        assert not result.successful
        (result,) = node.set_parameters([Parameter("load_mass", value=50000.0)])
        assert result.successful, result.reason
        assert node.crane.load.mass == 50000.0
        assert node.get_parameter("load_mass").value == 50000.0
    finally:
        node.destroy_node()


def test_check_runtime_update_refuses_non_runtime_parameters(example_crane):
    assert "restart" in parameters.check_runtime_update("frame_id", "x", example_crane)
    assert parameters.check_runtime_update("command_timeout", 1.0, example_crane) is None
    assert parameters.check_runtime_update("load_mass", 1.0e3, example_crane) is None


def test_every_parameter_is_documented(repo_root):
    text = (repo_root / "docs" / "node.md").read_text()
    for spec in parameters.specs():
        assert f"| `{spec.name}` |" in text, spec.name
