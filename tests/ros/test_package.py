"""The ROS 2 (ament_python) package: ``colcon build`` in a workspace in tmp_path, what it
installs where ``ros2 run`` / ``ros2 launch`` look (the ament index, ``lib/vinenav/``,
``share/vinenav/``), and the built node started as ``ros2 run`` starts it, in a namespace.

colcon runs with this interpreter (it builds with ``sys.executable``, so the node's script
gets an interpreter with rclpy); it comes from the interpreter itself or from ``.colcon/``,
where scripts/install.sh puts it (``pip install --target``: colcon-core pins setuptools<80 and
pytest plugins that the main environment must not get). ``ros2 run`` and ``ros2 launch``
themselves (ros2cli, launch, launch_ros) have no PyPI wheel: see docs/guide/ros.md.
"""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest

ROOT = Path(__file__).resolve().parents[2]
COLCON_DIR = ROOT / ".colcon"
#: what a workspace checkout needs to build (tests and docs are not installed)
SOURCES = ("package.xml", "setup.py", "setup.cfg", "pyproject.toml", "README.md", "resource", "src")


def _colcon_path() -> str | None:
    """PYTHONPATH entry that makes ``python -m colcon`` work here, "" if it already does."""
    if importlib.util.find_spec("colcon_core") and importlib.util.find_spec("colcon_ros"):
        return ""
    if (COLCON_DIR / "colcon_core").is_dir() and (COLCON_DIR / "colcon_ros").is_dir():
        return str(COLCON_DIR)
    return None


def test_manifest_matches_the_python_package() -> None:
    """package.xml: format 3, ament_python, the pip package's name and version."""
    import tomllib

    root = ET.parse(ROOT / "package.xml").getroot()
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert root.get("format") == "3"
    assert (root.findtext("name"), root.findtext("version")) == (
        project["name"],
        project["version"],
    )
    assert root.findtext("export/build_type") == "ament_python"
    deps = {e.text for e in root.findall("exec_depend")}
    assert {"rclpy", "sensor_msgs", "geometry_msgs", "std_msgs", "diagnostic_msgs"} <= deps
    assert {"launch", "launch_ros"} <= deps  # the launch file's imports
    assert (ROOT / "resource" / "vinenav").read_text() == ""  # the ament index marker
    scripts = project["scripts"]
    assert scripts["vinenav_node"] == "vinenav.ros.ros2_node:main"
    assert scripts["vinenav_node_ros1"] == "vinenav.ros.ros1_node:main"


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """``colcon build`` of a workspace holding a copy of this checkout; its install/vinenav."""
    extra = _colcon_path()
    if extra is None:
        pytest.skip(
            "colcon is not installed (scripts/install.sh puts colcon-core and colcon-ros in "
            ".colcon/): the colcon build is not tested"
        )
    ws = tmp_path_factory.mktemp("ws")
    pkg = ws / "src" / "vinenav"
    pkg.mkdir(parents=True)
    for name in SOURCES:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, pkg / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy2(src, pkg / name)
    env = {**os.environ, "PYTHONPATH": extra}
    env.pop("AMENT_PREFIX_PATH", None)
    result = subprocess.run(
        [sys.executable, "-m", "colcon", "--log-base", str(ws / "log"), "build"],
        cwd=ws,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "Finished <<< vinenav" in result.stdout
    return ws / "install" / "vinenav"


def _site_packages(prefix: Path) -> Path:
    (site,) = prefix.glob("lib/python3*/site-packages")
    return site


def _run_env(prefix: Path) -> dict[str, str]:
    """What sourcing install/setup.bash gives the node: the ament index and the installed
    Python package (not this checkout's src/)."""
    env = {**os.environ, "AMENT_PREFIX_PATH": str(prefix)}
    env["PYTHONPATH"] = str(_site_packages(prefix))
    return env


def test_colcon_installs_what_ros2_run_and_launch_look_for(installed: Path) -> None:
    share = installed / "share"
    assert (share / "ament_index/resource_index/packages/vinenav").is_file()
    assert (share / "vinenav/package.xml").read_text() == (ROOT / "package.xml").read_text()
    for name in ("launch/vinenav.launch.py", "params/vinenav.yaml", "params/vinenav_ros1.yaml"):
        assert (share / "vinenav" / name).read_text() == (
            ROOT / "src/vinenav/ros" / name
        ).read_text(), name
    for exe in ("vinenav_node", "vinenav_node_ros1"):
        path = installed / "lib" / "vinenav" / exe
        assert path.is_file() and os.access(path, os.X_OK), exe
        # the interpreter that built it: the one with rclpy
        assert path.read_text().splitlines()[0] == f"#!{sys.executable}"
    assert (_site_packages(installed) / "vinenav" / "ros" / "ros2_node.py").is_file()


def test_the_ament_index_finds_the_node(installed: Path) -> None:
    """ros2 run resolves ``vinenav vinenav_node`` as <prefix of vinenav>/lib/vinenav/vinenav_node
    from the ament index; the launch file picks the package there, and PATH without it."""
    pytest.importorskip("ament_index_python")
    probe = (
        "import runpy, sys\n"
        "from ament_index_python.packages import get_package_prefix\n"
        "print(get_package_prefix('vinenav'))\n"
        f"mod = runpy.run_path({str(installed / 'share/vinenav/launch/vinenav.launch.py')!r})\n"
        "print(mod['node_package']())\n"
    )
    env = _run_env(installed)
    out = subprocess.run(
        [sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == [str(installed), "vinenav"]
    env.pop("AMENT_PREFIX_PATH")
    env["PYTHONPATH"] = str(ROOT / "src")
    launch_file = ROOT / "src/vinenav/ros/launch/vinenav.launch.py"
    probe = f"import runpy; print(runpy.run_path({str(launch_file)!r})['node_package']())"
    out = subprocess.run(
        [sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["None"]  # a pip install: launch_ros runs vinenav_node from PATH


@pytest.mark.ros2
def test_the_built_node_runs_in_a_namespace(
    installed: Path, ros2: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """What ``ros2 run vinenav vinenav_node --ros-args -r __ns:=/j100_0001 --params-file
    share/vinenav/params/vinenav.yaml`` runs: the installed script with the installed
    package and parameter file; it drives on the namespaced topics."""
    import ros2_driver
    from ros_helpers import lane_pair, start_process

    for key, value in _run_env(installed).items():
        monkeypatch.setenv(key, value)
    exe = [str(installed / "lib" / "vinenav" / "vinenav_node")]
    params = installed / "share" / "vinenav" / "params" / "vinenav.yaml"
    cmd = ros2_driver.launch_module().node_command(
        params, {"planner.model": "none"}, exe, "vinenav", "/j100_0001"
    )
    driver = ros2_driver.Driver(
        start_process(cmd, tmp_path / "node.log"), "vinenav", "/j100_0001", True
    )
    try:
        driver.wait_ready()
        state = driver.state_for(driver.send_pair(*lane_pair(15.0)))
        assert state["source"] == "depth"
        assert driver.spin_until(lambda: "/j100_0001/cmd_vel" in driver.node_topics()[0], 10.0)
    finally:
        driver.close()


def test_the_roslaunch_file_starts_the_ros1_node_with_its_defaults() -> None:
    """roslaunch is not installed here: the XML is checked against what it names (the console
    script, the shipped ROS 1 parameter file, the remap a Jackal needs)."""
    import tomllib

    launch = ROOT / "src/vinenav/ros/launch/vinenav_ros1.launch"
    root = ET.parse(launch).getroot()
    args = {a.get("name"): a.get("default") for a in root.findall("arg")}
    assert args["params_file"] == "$(dirname)/../params/vinenav_ros1.yaml"
    assert (launch.parent / "../params/vinenav_ros1.yaml").resolve().is_file()
    assert args["cmd_vel"] == "cmd_vel"
    (group,) = root.findall("group")
    assert group.get("ns") == "$(arg namespace)"
    (node,) = group.findall("node")
    scripts = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["scripts"]
    assert (node.get("pkg"), node.get("type")) == ("vinenav", "vinenav_node_ros1")
    assert scripts[node.get("type")] == "vinenav.ros.ros1_node:main"
    assert node.get("args") == "--params-file $(arg params_file)"
    assert [(r.get("from"), r.get("to")) for r in node.findall("remap")] == [
        ("cmd_vel", "$(arg cmd_vel)")
    ]
