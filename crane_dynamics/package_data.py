"""Where the package's shipped configuration is: the crane files, the scenarios, the node's
parameters.

With ``colcon build`` they are installed in ``share/crane_dynamics/config`` (found through the
ament index); in the venv's editable install there is no share directory, and they are the
``config/`` next to the package in the source tree. Every default path of the node and the
commands comes from here, so that an installed package finds what a checkout finds.
"""

from __future__ import annotations

from pathlib import Path

PACKAGE = "crane_dynamics"
DEFAULT_CRANE_FILE = "polar_crane.yaml"  # the paper's example crane
DEFAULT_SCENARIO_FILE = Path("scenarios") / "paper_lift.yaml"  # the paper's lift
SOURCE_CONFIG_DIR = Path(__file__).resolve().parent.parent / "config"


def config_dir() -> Path | None:
    """The package's config directory: the installed share first, else the source
    checkout's; None if neither exists."""
    try:
        from ament_index_python.packages import get_package_share_directory

        share = Path(get_package_share_directory(PACKAGE)) / "config"
        if share.is_dir():
            return share
    except (ImportError, LookupError, OSError, ValueError):
        # PackageNotFoundError is a KeyError; an unset AMENT_PREFIX_PATH raises OSError.
        pass
    return SOURCE_CONFIG_DIR if SOURCE_CONFIG_DIR.is_dir() else None


def config_file(name: str | Path) -> Path:
    """The shipped config ``name`` (relative to the config directory). Where there is none,
    the source tree's path, which a reader then reports as missing in one line."""
    directory = config_dir()
    return (directory if directory is not None else SOURCE_CONFIG_DIR) / name
