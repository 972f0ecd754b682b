"""Render what RViz or Foxglove shows of a running crane_node into docs/ros_scene.png.

Runs the node in-process (the example crane, the block started off its equilibrium so that it
swings), takes the ``markers`` and ``hook_odom`` it publishes after ``--time`` seconds of
simulation and the TF frames it builds (:class:`crane_dynamics.interface.tf.CraneFrames`), and
draws them with matplotlib 3D: sheaves and drum as their rims, rope spans coloured by tension
(green 0 N, red at the crane's tension limit), and the frames' axes (x red, y green, z blue).

    .venv/bin/python scripts/render_ros_scene.py [--out docs/ros_scene.png] [--time 3.0]
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import rclpy
from nav_msgs.msg import Odometry
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from scipy.spatial.transform import Rotation
from visualization_msgs.msg import Marker, MarkerArray

from crane_dynamics.interface import (
    messages,
    tf,
)
from crane_dynamics.node.crane_node import CraneNode

REPO = Path(__file__).resolve().parents[1]


def capture(sim_time: float) -> tuple[CraneNode, MarkerArray, Odometry]:
    """Run the node until its markers at ``sim_time`` are out; return them and the odometry."""
    context = Context()
    rclpy.init(context=context)
    try:
        node = CraneNode(
            context=context,
            parameter_overrides=[
                Parameter("start_position", value=[0.35, 0.25, -8.0]),
                Parameter("marker_rate", value=50.0),
            ],
        )
        probe = rclpy.create_node("scene_probe", context=context)
        markers: list[MarkerArray] = []
        odoms: list[Odometry] = []
        probe.create_subscription(MarkerArray, "markers", markers.append, 100)
        probe.create_subscription(Odometry, "hook_odom", odoms.append, 100)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        executor.add_node(probe)
        target_ns = node.stamp_ns(int(sim_time * 1e9))
        while not (
            markers
            and odoms
            and messages.stamp_to_ns(markers[-1].markers[0].header.stamp) >= target_ns
        ):
            executor.spin_once(timeout_sec=0.05)
        marker = markers[-1]
        stamp = marker.markers[0].header.stamp
        while not any(o.header.stamp == stamp for o in odoms):
            executor.spin_once(timeout_sec=0.05)
        odom = next(o for o in odoms if o.header.stamp == stamp)
        executor.shutdown()
        probe.destroy_node()
        node.destroy_node()
        return node, marker, odom
    finally:
        rclpy.try_shutdown(context=context)


def _rotation(q) -> Rotation:
    return Rotation.from_quat([q.x, q.y, q.z, q.w])


def _point(p) -> np.ndarray:
    return np.array([p.x, p.y, p.z])


def draw_cylinder(ax, marker: Marker) -> None:
    """A CYLINDER marker (axis = local z) as its two rims and four generators."""
    centre, rotation = _point(marker.pose.position), _rotation(marker.pose.orientation)
    radius, half = marker.scale.x / 2.0, marker.scale.z / 2.0
    angles = np.linspace(0.0, 2.0 * np.pi, 73)
    colour = (marker.color.r, marker.color.g, marker.color.b)
    for z in (-half, half):
        rim = np.stack(
            [radius * np.cos(angles), radius * np.sin(angles), np.full_like(angles, z)], axis=1
        )
        ax.plot(*(centre + rotation.apply(rim)).T, color=colour, lw=1.2, axlim_clip=True)
    for angle in np.linspace(0.0, 2.0 * np.pi, 4, endpoint=False):
        line = np.array(
            [
                [radius * np.cos(angle), radius * np.sin(angle), -half],
                [radius * np.cos(angle), radius * np.sin(angle), half],
            ]
        )
        ax.plot(*(centre + rotation.apply(line)).T, color=colour, lw=0.6, axlim_clip=True)


def draw_rope(ax, marker: Marker) -> None:
    points = [_point(p) for p in marker.points]
    steps = np.linspace(0.0, 1.0, 400)[:, None]
    for index in range(0, len(points), 2):
        colour = marker.colors[index]
        start, end = points[index], points[index + 1]
        # Sampled densely: the view clips at its limits point by point, and a span runs far
        # outside a close-up.
        ax.plot(
            *(start + steps * (end - start)).T,
            color=(colour.r, colour.g, colour.b),
            lw=1.5,
            axlim_clip=True,
        )


def draw_frame(ax, origin: np.ndarray, rotation: Rotation, length: float, label: str = "") -> None:
    for axis, colour in zip(np.eye(3), ("#d62728", "#2ca02c", "#1f77b4")):
        ax.plot(
            *np.stack([origin, origin + length * rotation.apply(axis)]).T,
            color=colour,
            lw=2.0,
            axlim_clip=True,
        )
    if label:
        ax.text(*(origin + np.array([0.05, 0.05, -0.12])), label, fontsize=8)


def frames(node: CraneNode, odom: Odometry) -> list[tuple[np.ndarray, Rotation, str]]:
    """Every TF frame in the world frame: the trolley, the block, the axles."""
    block_origin = _point(odom.pose.pose.position)
    block_rotation = _rotation(odom.pose.pose.orientation)
    out = [
        (np.zeros(3), Rotation.identity(), node._frames.frame_id),
        (block_origin, block_rotation, node._frames.block_frame_id),
    ]
    for transform in node._frames.static_transforms(odom.header.stamp):
        local = _point(transform.transform.translation)
        rotation = _rotation(transform.transform.rotation)
        if transform.header.frame_id == node._frames.block_frame_id:
            local, rotation = block_origin + block_rotation.apply(local), block_rotation * rotation
        out.append((local, rotation, transform.child_frame_id))
    return out


def render(node: CraneNode, markers: MarkerArray, odom: Odometry, out: Path) -> None:
    figure = plt.figure(figsize=(13, 6.5))
    block = _point(odom.pose.pose.position)
    views = [
        ("trolley: drum and fixed pulleys", np.array([0.0, 0.0, 0.6]), 1.6),
        ("hook block (moving, on /tf)", block + np.array([0.0, 0.0, 0.3]), 1.0),
    ]
    labelled = {
        node._frames.frame_id,
        node._frames.block_frame_id,
        node._frames.frame(tf.axle_frame("drum")),
        node._frames.frame(tf.axle_frame("pulley_5")),
    }
    for index, (title, centre, half) in enumerate(views):
        ax = figure.add_subplot(1, 2, index + 1, projection="3d")
        for marker in markers.markers:
            if marker.type == Marker.CYLINDER:
                draw_cylinder(ax, marker)
            elif marker.type == Marker.LINE_LIST:
                draw_rope(ax, marker)
        for origin, rotation, name in frames(node, odom):
            draw_frame(ax, origin, rotation, 0.25, name if name in labelled else "")
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - half, centre[2] + half)
        ax.set_box_aspect((1, 1, 1))
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.view_init(elev=18, azim=-60)
        ax.set_title(title, fontsize=10)
    t = messages.stamp_to_ns(odom.header.stamp) - node.stamp_ns(0)
    figure.suptitle(
        f"crane_node at t = {t * 1e-9:.2f} s: markers, TF frames (x red, y green, "
        "z blue), rope coloured by tension",
        fontsize=11,
    )
    figure.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(out, dpi=110)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", default=str(REPO / "docs" / "ros_scene.png"))
    parser.add_argument("--time", type=float, default=3.0, help="simulated seconds (default 3)")
    args = parser.parse_args()
    node, markers, odom = capture(args.time)
    render(node, markers, odom, Path(args.out))
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
