"""``colcon build`` installs what ``ros2 run crane_dynamics crane_node`` needs, and it runs.

The package's files are copied to a temporary source folder (so the build neither crawls the
venv nor writes into the checkout), built with colcon from the venv, and the installed
executable is started exactly as ``ros2 run`` would after sourcing the install: the installed
site-packages on PYTHONPATH and the install prefix on AMENT_PREFIX_PATH.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from pathlib import Path

import pytest
from node_helpers import run_until_publishing, stop

pytestmark = [pytest.mark.ros, pytest.mark.slow]

PACKAGE_FILES = (
    "setup.py",
    "setup.cfg",
    "pyproject.toml",
    "package.xml",
    "resource",
    "config",
    "launch",
    "crane_dynamics",
    "test",
    "docs",
)


@pytest.fixture(scope="module")
def install(tmp_path_factory, repo_root) -> Path:
    base = tmp_path_factory.mktemp("colcon")
    source = base / "src" / "crane_dynamics"
    source.mkdir(parents=True)
    for name in PACKAGE_FILES:
        origin = repo_root / name
        if origin.is_dir():
            shutil.copytree(
                origin,
                source / name,
                ignore=shutil.ignore_patterns("__pycache__", "*.egg-info", "*.mcap"),
            )
        else:
            shutil.copy2(origin, source / name)
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "colcon",
            "--log-base",
            str(base / "log"),
            "build",
            "--paths",
            str(source),
            "--build-base",
            str(base / "build"),
            "--install-base",
            str(base / "install"),
        ],
        cwd=base,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    return base / "install"


def test_install_layout_is_what_ros2_run_needs(install):
    prefix = install / "crane_dynamics"
    executable = prefix / "lib" / "crane_dynamics" / "crane_node"
    assert executable.is_file() and os.access(executable, os.X_OK)
    assert (
        prefix / "share" / "ament_index" / "resource_index" / "packages" / "crane_dynamics"
    ).is_file()
    share = prefix / "share" / "crane_dynamics"
    assert (share / "package.xml").is_file()
    assert (share / "config" / "polar_crane.yaml").is_file()
    assert (share / "config" / "crane_node.yaml").is_file()
    # ros2 launch crane_dynamics crane.launch.py, and the saved RViz and Foxglove views.
    assert (share / "launch" / "crane.launch.py").is_file()
    assert (share / "config" / "crane.rviz").is_file()
    assert (share / "config" / "foxglove_layout.json").is_file()
    # What `crane_node --help` points to.
    assert (share / "doc" / "node.md").is_file()


def sourced(install: Path) -> tuple[Path, dict[str, str]]:
    """The installed site-packages and the environment ``source install/setup.bash`` gives."""
    prefix = install / "crane_dynamics"
    (site,) = (prefix / "lib").glob("python3*/site-packages")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")]).rstrip(os.pathsep)
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([str(prefix), sys.prefix])
    return site, env


def test_installed_executable_runs_like_ros2_run(install):
    prefix = install / "crane_dynamics"
    site, env = sourced(install)
    executable = prefix / "lib" / "crane_dynamics" / "crane_node"
    share = prefix / "share" / "crane_dynamics"
    process, pose = run_until_publishing(
        [str(executable), "--ros-args", "--params-file", str(share / "config" / "crane_node.yaml")],
        env=env,
    )
    code, err = stop(process, signal.SIGINT)
    assert code == 0, err
    # The default crane came from the installed share, found through the ament index, and
    # the code from the installed site-packages, not from the checkout.
    assert f"from {share / 'config' / 'polar_crane.yaml'}" in err
    probe = subprocess.run(
        [sys.executable, "-c", "import crane_dynamics.node.crane_node as m; print(m.__file__)"],
        env=env,
        cwd=install,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert probe.stdout.strip().startswith(str(site)), probe.stdout + probe.stderr
    # The node runs in a test namespace of its own, which prefixes its frames (frame_prefix).
    assert pose.header.frame_id.endswith("/world")


def test_installed_help_points_to_the_installed_docs(install):
    prefix = install / "crane_dynamics"
    _, env = sourced(install)
    result = subprocess.run(
        [str(prefix / "lib" / "crane_dynamics" / "crane_node"), "--help"],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert result.returncode == 0
    assert f"see {prefix / 'share' / 'crane_dynamics' / 'doc' / 'node.md'}." in result.stderr


def test_installed_commands_find_the_installed_crane(install):
    """``ros2 run crane_dynamics crane-dynamics modes`` (and ``compile``, which the docs ask
    for after an install) default to the paper's crane in the installed share, not to a
    ``config/`` beside the installed code, where there is none."""
    _, env = sourced(install)
    command = install / "crane_dynamics" / "lib" / "crane_dynamics" / "crane-dynamics"
    for args in (["modes", "--heights", "-20"], ["compile"]):
        result = subprocess.run(
            [str(command), *args], env=env, cwd=install, capture_output=True, text=True, timeout=600
        )
        assert result.returncode == 0, result.stdout + result.stderr
        assert args[0] != "modes" or "paper_polar_crane" in result.stdout


def test_colcon_test_runs_pytest(install):
    """``colcon test`` runs the package's pytest suite (not unittest, which finds nothing):
    here the fast, ROS-free part of it, and the result counts its tests."""
    base = install.parent
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "colcon",
            "--log-base",
            str(base / "log"),
            "test",
            "--paths",
            str(base / "src" / "crane_dynamics"),
            "--build-base",
            str(base / "build"),
            "--install-base",
            str(install),
            "--test-result-base",
            str(base / "test_results"),
            "--pytest-args",
            "-m",
            "not ros and not slow",
            "test/test_drive.py",
        ],
        cwd=base,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    report = next((base / "test_results").rglob("pytest.xml")).read_text()
    assert 'tests="3"' in report and 'failures="0"' in report and 'errors="0"' in report
