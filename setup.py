"""ament_python packaging: `colcon build` installs the executables in lib/crane_dynamics."""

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
        (f"share/{PACKAGE}/config/studies", glob("config/studies/*.yaml")),
    ],
    install_requires=["setuptools"],
    # `crane-dynamics study` (crane_dynamics.study): pip install crane_dynamics[study]
    extras_require={"study": ["dask==2026.8.0", "distributed==2026.8.0", "pyarrow==26.0.1",
                              "pandas==3.1.1", "bokeh==3.9.2", "SALib==1.6.0"]},
    zip_safe=True,
    maintainer="crane_dynamics developers",
    maintainer_email="crane-dynamics@example.com",
    description="Hook-block dynamics of a polar crane: ROS 2 node and tools",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "crane_node = crane_dynamics.node.crane_node:main",
            "crane-dynamics = crane_dynamics.cli:main",
        ],
    },
)
