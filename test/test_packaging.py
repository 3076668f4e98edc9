"""The `ros2 run` contract, tested with what exists here (no ros2 CLI): colcon puts every
executable in install/subsea_imu_ros/lib/subsea_imu_ros/, and after sourcing install/setup.bash the
ament index resolves the package to that prefix -- what `ros2 run subsea_imu_ros <exe>` does."""

import ast
import os
import subprocess
import sys
import xml.etree.ElementTree as ET

from conftest import REPO, installed_executable


def _declared_executables() -> dict:
    tree = ast.parse((REPO / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Assign) and any(getattr(t, "id", "") == "EXECUTABLES" for t in node.targets):
            return ast.literal_eval(node.value)
    raise AssertionError("setup.py has no EXECUTABLES table")


def test_package_xml_is_format3_ament_python_with_required_depends():
    root = ET.parse(REPO / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == "subsea_imu_ros"
    assert root.find("export/build_type").text == "ament_python"
    exec_deps = {e.text for e in root.findall("exec_depend")}
    for dep in ("rclpy", "sensor_msgs", "nav_msgs", "geometry_msgs", "std_srvs", "rosgraph_msgs",
                "python3-numpy", "python3-scipy", "python3-rosbags-pip"):
        assert dep in exec_deps
    assert "python3-pytest" in {e.text for e in root.findall("test_depend")}


def test_colcon_build_installs_every_executable_into_lib_package(colcon_install):
    exes = _declared_executables()
    assert "subsea-imu" in exes
    for name in exes:
        path = installed_executable(colcon_install, name)
        assert path.is_file(), f"{name} not installed at {path}"
        assert os.access(path, os.X_OK)


def test_sourced_setup_bash_resolves_package_prefix_through_ament_index(colcon_install):
    script = (
        f"source {colcon_install}/setup.bash && "
        f"{sys.executable} -c \"from ament_index_python.packages import get_package_prefix as g; "
        "print(g('subsea_imu_ros'))\""
    )
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH")}
    out = subprocess.run(["bash", "-c", script], capture_output=True, text=True, env=env, timeout=60)
    assert out.returncode == 0, out.stderr
    prefix = out.stdout.strip()
    assert prefix == str(colcon_install / "subsea_imu_ros")
    # what ros2 run then executes:
    for name in _declared_executables():
        assert os.path.isfile(os.path.join(prefix, "lib", "subsea_imu_ros", name))


def test_installed_cli_runs_help(colcon_install, ros_env):
    exe = installed_executable(colcon_install, "subsea-imu")
    out = subprocess.run([str(exe), "--help"], capture_output=True, text=True, env=ros_env, timeout=60)
    assert out.returncode == 0, out.stderr
    assert "usage" in out.stdout.lower()
