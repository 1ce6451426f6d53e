"""ament_python package setup: ``colcon build`` installs the executables into lib/floating_body_node/."""

from glob import glob

from setuptools import find_packages, setup

package_name = "floating_body_node"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "bench"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml") + glob("config/*.npz") + glob("config/*.json")
         + glob("config/*.rviz")),
    ] + [
        # the bundled wave bags and their replays (bags/<name>/..., bags/replay/<name>/...)
        ("share/" + package_name + "/" + d.rstrip("/"), glob(d + "*"))
        for d in sorted(glob("bags/*/") + glob("bags/replay/*/"))
        if d.rstrip("/") != "bags/replay"
    ],
    # bounded to the releases the test suite has passed with (a new major or minor release of numpy or
    # scipy changes round-off that some comparisons are close to): widen after the suite passes on it
    install_requires=["setuptools", "numpy>=2.4,<2.5", "scipy>=1.17,<1.18", "pyyaml>=6,<7",
                      "matplotlib>=3.11,<3.12", "sympy>=1.14,<1.15", "mcap>=1.1,<2", "zstandard>=0.26,<1",
                      "threadpoolctl>=3,<4", "dask>=2026.8,<2027", "distributed>=2026.8,<2027"],
    extras_require={
        "bem": ["capytaine==3.0.0"],
        "test": ["pytest>=9,<10", "rosbags>=0.11,<0.12", "flake8>=7,<8", "pydocstyle>=6.3,<7"],
    },
    zip_safe=True,
    maintainer="Floating Body Engineering",
    maintainer_email="engineering@floating-body.example.com",
    description="Real-time motions and crane loads of a floating vessel with generalized modes.",
    license="Apache-2.0",
    tests_require=["pytest"],
    entry_points={
        "console_scripts": [
            "floating-body = floating_body_node.cli:main",
            "floating_body_node = floating_body_node.node.ros_node:run",
        ],
    },
)
