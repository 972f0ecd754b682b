"""Helpers for the tests that run crane_node: the executable as a process, a probe node that
commands one crane and keeps what it publishes, and the in-process world of the ``world``
fixture (conftest).

Every function here starts rclpy or a node process: a test module that imports this module
carries the ``ros`` marker (test_suite_markers.py checks it).
"""

from __future__ import annotations

import subprocess
import sys
import time
import uuid
from pathlib import Path

import rclpy
from conftest import DEADLINE_SCALE, spin_until
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64, Float64MultiArray
from std_srvs.srv import Trigger
from visualization_msgs.msg import MarkerArray

from crane_dynamics.node.crane_node import CraneNode
from crane_dynamics.recording.recorder import open_recorder

# ---------------------------------------------------------------- crane_node as a process

VENV_EXECUTABLE = Path(sys.prefix) / "bin" / "crane_node"


def node_command() -> list[str]:
    assert VENV_EXECUTABLE.is_file(), f"{VENV_EXECUTABLE} missing: run scripts/setup.sh"
    return [str(VENV_EXECUTABLE)]


def unique_namespace() -> str:
    # Concurrent runs on the machine share DDS domain 0: keep each test's topics apart.
    return f"/t{uuid.uuid4().hex[:10]}"


def run_until_publishing(
    command: list[str], env: dict | None = None, namespace: str | None = None, timeout: float = 30.0
):
    """Start ``command`` in ``namespace``; return (process, first hook_pose) once it publishes."""
    namespace = namespace or unique_namespace()
    process = subprocess.Popen(
        [*command, "--ros-args", "-r", f"__ns:={namespace}"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    context = Context()
    rclpy.init(context=context)
    try:
        node = rclpy.create_node("listener", namespace=namespace, context=context)
        poses: list[PoseStamped] = []
        node.create_subscription(PoseStamped, "hook_pose", poses.append, 10)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        spin_until(executor, lambda: bool(poses) or process.poll() is not None, timeout)
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    if not poses:
        process.kill()
        out, err = process.communicate()
        raise AssertionError(
            f"the node published no hook_pose in {timeout} s (exit {process.returncode}):\n{err}"
        )
    return process, poses[0]


def stop(process: subprocess.Popen, sig: int, timeout: float = 15.0) -> tuple[int, str]:
    process.send_signal(sig)
    try:
        _, err = process.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        _, err = process.communicate()
        raise AssertionError(f"no exit within {timeout} s of signal {sig}:\n{err}") from None
    return process.returncode, err


# ---------------------------------------------------------------- crane_node in-process

DEEP = QoSProfile(depth=200)  # the probe must not lose any message of a burst


class Probe:
    """A node that commands one crane and keeps everything it publishes, in arrival order."""

    def __init__(self, context, namespace="/", name="probe"):
        self.node = rclpy.create_node(name, namespace=namespace, context=context)
        self.poses: list[PoseStamped] = []
        self.joints: list[JointState] = []
        self.tensions: list[Float64MultiArray] = []
        self.applied: list[JointState] = []
        self.diagnostics: list[DiagnosticStatus] = []
        self.clock: list[Clock] = []
        self.markers: list[MarkerArray] = []
        sub = self.node.create_subscription
        sub(PoseStamped, "hook_pose", self.poses.append, DEEP)
        sub(JointState, "joint_states", self.joints.append, DEEP)
        sub(Float64MultiArray, "rope_tensions", self.tensions.append, DEEP)
        sub(JointState, "crane_node/applied_drum_speed", self.applied.append, DEEP)
        sub(Clock, "/clock", self.clock.append, DEEP)
        sub(MarkerArray, "markers", self.markers.append, DEEP)
        sub(DiagnosticArray, "/diagnostics", self._on_diagnostics, DEEP)
        self.command = self.node.create_publisher(Float64, "drum_speed_cmd", 10)
        self.reset = self.node.create_client(Trigger, "crane_node/reset")
        self.namespace = self.node.get_namespace().rstrip("/")

    def _on_diagnostics(self, msg: DiagnosticArray) -> None:
        for status in msg.status:
            if status.name.startswith(f"{self.namespace}/crane_node"):
                self.diagnostics.append(status)

    def send(self, value: float) -> None:
        self.command.publish(Float64(data=value))

    def last_diagnostic(self) -> dict:
        status = self.diagnostics[-1]
        return {
            "level": status.level,
            "message": status.message,
            **{kv.key: kv.value for kv in status.values},
        }


class World:
    """Builds nodes and probes in one executor on ``context``; :meth:`close` destroys them
    (the ``world`` fixture, conftest, runs the nodes on the tick clock)."""

    def __init__(self, context) -> None:
        self.context = context
        self._executor = SingleThreadedExecutor(context=context)
        self._made: list = []

    def crane(self, namespace="/", simulator_factory=None, **params) -> CraneNode:
        node = CraneNode(
            recorder_factory=open_recorder,
            simulator_factory=simulator_factory,
            context=self.context,
            namespace=namespace,
            parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
        )
        self.add(node)
        return node

    def probe(self, namespace="/") -> Probe:
        probe = Probe(self.context, namespace)
        self.add(probe.node)
        return probe

    def add(self, node) -> None:
        """Spin ``node`` (a bare listener) with the others; destroyed after the test."""
        self._made.append(node)
        self._executor.add_node(node)

    def spin(self, done, timeout, every=None) -> bool:
        return spin_until(self._executor, done, timeout, every)

    def connect(self, node: CraneNode) -> None:
        """Wait (bounded) until each state topic of ``node`` has a subscriber."""
        deadline = time.monotonic() + 5.0 * DEADLINE_SCALE
        names = ("hook_pose", "joint_states", "rope_tensions", "~/applied_drum_speed")
        while time.monotonic() < deadline:
            if all(node._pubs[n].get_subscription_count() > 0 for n in names):
                return
            time.sleep(0.005)
        raise AssertionError("probe did not discover the node within 5 s")

    def call(self, client, request, timeout=5.0):
        assert client.wait_for_service(timeout_sec=timeout)
        future = client.call_async(request)
        assert self.spin(future.done, timeout), "service call timed out"
        return future.result()

    def close(self) -> None:
        for node in self._made:
            self._executor.remove_node(node)
            node.destroy_node()
