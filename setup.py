"""ament_python packaging for subsea_imu_ros.

Console scripts and the node scripts are installed to ``lib/subsea_imu_ros`` (see setup.cfg) so that
``ros2 run subsea_imu_ros <name>`` finds them.  Only implemented executables are listed.
"""

from glob import glob

from setuptools import find_packages, setup

PACKAGE = "subsea_imu_ros"

# name -> "module:function" (a console script) or a script file (the node executables: their first
# line installs quiet signal handlers, see subsea_imu_ros/entry.py); every entry must be a working
# executable (no stubs).
EXECUTABLES = {
    "subsea-imu": "subsea_imu_ros.cli:main",
    "replay": "subsea_imu_ros/scripts/replay",
    "calibration": "subsea_imu_ros/scripts/calibration",
    "integrator": "subsea_imu_ros/scripts/integrator",
    "summary": "subsea_imu_ros/scripts/summary",
    "pipeline": "subsea_imu_ros/scripts/pipeline",
}

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + PACKAGE]),
        ("share/" + PACKAGE, ["package.xml"]),
        ("share/" + PACKAGE + "/msg_conventions", glob("msg_conventions/*")),
    ],
    install_requires=["setuptools", "numpy", "scipy", "pyyaml", "rosbags", "mcap"],
    extras_require={"report": ["matplotlib"]},
    zip_safe=True,
    maintainer="subsea_imu_ros developers",
    maintainer_email="dev@subsea-imu-ros.invalid",
    description="Low-cost IMU processing for sub-sea launches on ROS 2 Jazzy",
    license="Apache-2.0",
    tests_require=["pytest"],
    scripts=[target for target in EXECUTABLES.values() if ":" not in target],
    entry_points={
        "console_scripts": [f"{name} = {target}" for name, target in EXECUTABLES.items() if ":" in target],
    },
)
