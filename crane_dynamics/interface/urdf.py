"""The crane's robot description (URDF) built from a :class:`~crane_dynamics.model.config.Crane`.

This module owns the URDF that the node publishes on ``robot_description`` and that
``crane-dynamics urdf CONFIG`` prints. Its tree matches :mod:`crane_dynamics.interface.tf`:

- the root link is the trolley (the node's ``trolley_frame_id``, default ``crane_trolley``),
  which carries the drum and the fixed pulleys; the node's ``/tf`` places it under the bridge
  and the world frame (:mod:`crane_dynamics.interface.tf`);
- the block link (``block_frame_id``) hangs from it on a *floating* joint: its transform is the
  node's ``/tf`` (``robot_state_publisher`` skips floating joints);
- each rotating part has a fixed ``<joint>_axle`` link on its carrier (origin at its centre, z
  along its shaft) and a link named like its joint that turns on a *continuous* joint of the
  same name as on ``joint_states`` (``drum``, ``pulley_<id>``) about z, so that
  ``robot_state_publisher`` turns every sheave as the node reports it;
- visuals are cylinders of the pulleys' pitch diameters and of the drum's pitch diameter and
  grooved length; the block link carries the block's mass and inertia.

Link names carry no prefix: ``robot_state_publisher``'s ``frame_prefix`` (and RViz's RobotModel
"TF Prefix") add the node's ``frame_prefix``. The XML is built with :mod:`xml.etree`.

:func:`robot_description_trees` splits the same description into the trolley's tree (root the
trolley: the drum and the fixed pulleys) and the block's (root the block: its pulleys), with
no floating joint: one ``robot_state_publisher`` each turns the sheaves, and kdl_parser has
no floating joint to warn about (it would convert it to a fixed one); the block's pose comes
from the node's ``/tf``.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np

from crane_dynamics.interface.messages import (
    DEFAULT_BLOCK_FRAME_ID,
    DEFAULT_TROLLEY_FRAME_ID,
    DRUM_JOINT,
)
from crane_dynamics.interface.qos import Qos
from crane_dynamics.interface.tf import Mount, axle_frame, mounts
from crane_dynamics.model.config import Crane

DESCRIPTION_TOPIC = "robot_description"
# Latched, as robot_state_publisher publishes it: a display started later still gets it.
DESCRIPTION_QOS = Qos(
    history="keep_last", depth=1, reliability="reliable", durability="transient_local"
)
SHEAVE_WIDTH = 0.08  # m, drawn thickness of a sheave (visual only; as the markers draw it)
BLOCK_MARK_RADIUS = 0.1  # m, a sphere drawn at the block's centroid (visual only)
MATERIALS = {
    "fixed_sheave": (0.5, 0.5, 0.5, 1.0),
    "block_sheave": (0.9, 0.6, 0.1, 1.0),
    "drum": (0.3, 0.3, 0.8, 0.8),
    "block": (0.9, 0.8, 0.1, 1.0),
}


def floating_joint_name(block_frame_id: str) -> str:
    """The name of the floating joint that carries the block."""
    return f"{block_frame_id}_floating"


def mount_joint_name(joint: str) -> str:
    """The fixed joint placing ``<joint>_axle`` on its carrier."""
    return f"{axle_frame(joint)}_mount"


def _number(value: float) -> str:
    """The shortest text that reads back as the same double."""
    return repr(float(value))


def _numbers(values: Sequence[float]) -> str:
    return " ".join(_number(v) for v in values)


def _origin(
    parent: ET.Element,
    xyz: Sequence[float] = (0.0, 0.0, 0.0),
    rpy: Sequence[float] = (0.0, 0.0, 0.0),
) -> None:
    ET.SubElement(parent, "origin", xyz=_numbers(xyz), rpy=_numbers(rpy))


def _cylinder_link(
    robot: ET.Element, name: str, radius: float, length: float, material: str
) -> None:
    link = ET.SubElement(robot, "link", name=name)
    visual = ET.SubElement(link, "visual")
    _origin(visual)
    geometry = ET.SubElement(visual, "geometry")
    ET.SubElement(geometry, "cylinder", radius=_number(radius), length=_number(length))
    ET.SubElement(visual, "material", name=material)


def _add_mount(robot: ET.Element, mount: Mount, carrier_link: str) -> None:
    axle = axle_frame(mount.joint)
    ET.SubElement(robot, "link", name=axle)
    fixed = ET.SubElement(robot, "joint", name=mount_joint_name(mount.joint), type="fixed")
    ET.SubElement(fixed, "parent", link=carrier_link)
    ET.SubElement(fixed, "child", link=axle)
    # URDF rpy is roll about x, then pitch about y, then yaw about z, all about fixed axes:
    # scipy's extrinsic "xyz" Euler angles.
    _origin(fixed, mount.centre, mount.rotation.as_euler("xyz"))
    if mount.joint == DRUM_JOINT:
        material = "drum"
    else:
        material = "block_sheave" if mount.carrier == "block" else "fixed_sheave"
    _cylinder_link(robot, mount.joint, mount.radius, mount.width, material)
    turning = ET.SubElement(robot, "joint", name=mount.joint, type="continuous")
    ET.SubElement(turning, "parent", link=axle)
    ET.SubElement(turning, "child", link=mount.joint)
    _origin(turning)
    ET.SubElement(turning, "axis", xyz="0 0 1")


def robot_description(
    crane: Crane,
    frame_id: str = DEFAULT_TROLLEY_FRAME_ID,
    block_frame_id: str = DEFAULT_BLOCK_FRAME_ID,
) -> str:
    """The URDF of ``crane`` as an XML string (see the module docstring); ``frame_id`` is the
    root link, the trolley."""
    return _description(crane, frame_id, block_frame_id, ("trolley", "block"))


def robot_description_trees(
    crane: Crane,
    frame_id: str = DEFAULT_TROLLEY_FRAME_ID,
    block_frame_id: str = DEFAULT_BLOCK_FRAME_ID,
) -> dict[str, str]:
    """The description as two URDFs without the floating joint: ``"trolley"`` (root
    ``frame_id``, the drum and the fixed pulleys) and ``"block"`` (root ``block_frame_id``,
    the block's pulleys)."""
    return {
        carrier: _description(crane, frame_id, block_frame_id, (carrier,))
        for carrier in ("trolley", "block")
    }


def _block_link(robot: ET.Element, crane: Crane, block_frame_id: str) -> None:
    block = ET.SubElement(robot, "link", name=block_frame_id)
    inertial = ET.SubElement(block, "inertial")
    _origin(inertial)
    ET.SubElement(inertial, "mass", value=_number(crane.block.mass))
    inertia = np.asarray(crane.block.inertia, dtype=float)
    ET.SubElement(
        inertial,
        "inertia",
        ixx=_number(inertia[0, 0]),
        ixy=_number(inertia[0, 1]),
        ixz=_number(inertia[0, 2]),
        iyy=_number(inertia[1, 1]),
        iyz=_number(inertia[1, 2]),
        izz=_number(inertia[2, 2]),
    )
    visual = ET.SubElement(block, "visual")
    _origin(visual)
    ET.SubElement(ET.SubElement(visual, "geometry"), "sphere", radius=_number(BLOCK_MARK_RADIUS))
    ET.SubElement(visual, "material", name="block")


def _description(
    crane: Crane, frame_id: str, block_frame_id: str, carriers: tuple[str, ...]
) -> str:
    """The URDF of the parts on ``carriers`` ("trolley", "block"); both: the whole crane, the
    block on its floating joint."""
    robot = ET.Element("robot", name=crane.name)
    for name, rgba in MATERIALS.items():
        material = ET.SubElement(robot, "material", name=name)
        ET.SubElement(material, "color", rgba=_numbers(rgba))
    if "trolley" in carriers:
        ET.SubElement(robot, "link", name=frame_id)
    if "block" in carriers:
        _block_link(robot, crane, block_frame_id)
    if len(carriers) == 2:
        floating = ET.SubElement(
            robot, "joint", name=floating_joint_name(block_frame_id), type="floating"
        )
        ET.SubElement(floating, "parent", link=frame_id)
        ET.SubElement(floating, "child", link=block_frame_id)
    for mount in mounts(crane, SHEAVE_WIDTH):
        carrier = "block" if mount.carrier == "block" else "trolley"
        if carrier in carriers:
            _add_mount(robot, mount, block_frame_id if carrier == "block" else frame_id)
    ET.indent(robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(robot, encoding="unicode") + "\n"
