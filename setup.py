"""ament_python packaging: `colcon build` installs the executables in lib/crane_dynamics.

The Python dependencies are declared here for pip (``install_requires``; the ``test`` extra is
what makes ``colcon test`` run pytest) and in package.xml for rosdep; requirements.txt pins the
versions the project is tested with. ``install_requires`` holds exactly the dependencies with
a rosdep key (test/test_dependencies.py keeps the two lists in step); those without one are
extras (``compression``, ``study``), and the feature that needs one says in one line what to
``pip install``. ROS 2 itself (rclpy, the message packages,
ament_index_python) comes from the ROS install (package.xml) or, in the project's venv, from
the pinned ``ros-jazzy-*`` wheels of requirements.txt: pip must not replace a ROS install's.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "crane_dynamics"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/scenarios", glob("config/scenarios/*.yaml")),
        # ros2 launch crane_dynamics crane.launch.py; the saved RViz and Foxglove views.
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
        (f"share/{PACKAGE}/config", glob("config/*.rviz") + glob("config/*.json")),
        (f"share/{PACKAGE}/config/studies", glob("config/studies/*.yaml")),
        # The documentation `crane_node --help` points to.
        (f"share/{PACKAGE}/doc", glob("docs/*.md")),
    ],
    install_requires=[
        "setuptools",
        "numpy>=1.26",
        "scipy>=1.11",
        "numba>=0.60",
        "PyYAML>=6.0",
        "tqdm>=4.60",
        "matplotlib>=3.8",
        "mcap>=1.2",
        "mcap-ros2-support>=0.5",
        "rosbags>=0.10",
        # crane_dynamics.control (linearize, control_system, LQR in docs/control.md)
        "control>=0.10.2",
        # crane-dynamics study's tables and Dask's dashboard (the rest is the study extra)
        "pandas>=2.2",
        "bokeh>=3.4",
    ],
    extras_require={
        # zstd and lz4 chunks in recordings (no rosdep key): pip install crane_dynamics[compression]
        "compression": ["zstandard>=0.22", "lz4>=4.3"],
        # `crane-dynamics study` (crane_dynamics.study): pip install crane_dynamics[study]
        "study": [
            "dask==2026.8.0",
            "distributed==2026.8.0",
            "pyarrow==26.0.1",
            "SALib==1.6.0",
        ],
        "test": ["pytest>=8", "hypothesis>=6.100", "urdfdom-py>=1.2"],
        "dev": [
            "pytest>=8",
            "hypothesis>=6.100",
            "ruff>=0.15",
            "mypy>=2.0",
            "import-linter>=2.0",
            "types-PyYAML",
            "types-tqdm",
        ],
    },
    tests_require=["pytest", "hypothesis"],
    zip_safe=True,
    maintainer="crane_dynamics developers",
    maintainer_email="crane-dynamics@example.com",
    description="Hook-block dynamics of a polar crane: ROS 2 node and tools",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "crane_node = crane_dynamics.cli:node_main",
            "crane-dynamics = crane_dynamics.cli:main",
        ],
    },
)
