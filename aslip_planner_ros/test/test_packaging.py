"""The package as ROS tools see it: package.xml declares every import of
the installed code, the launch file takes the usual arguments, one version."""

from __future__ import annotations

import ast
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# rosdep keys of the Python modules that are not ROS packages of their own name.
ROSDEP_KEYS = {
    "casadi": "casadi-pip",
    "matplotlib": "python3-matplotlib",
    "numpy": "python3-numpy",
    "psutil": "python3-psutil",
    "rosbags": "python3-rosbags-pip",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
}
OPTIONAL = {"distributed"}  # extras "cluster": aslip library build --scheduler only


def _imports(paths) -> set[str]:
    found = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found |= {alias.name.split(".")[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                found.add(node.module.split(".")[0])
    return found - set(sys.stdlib_module_names) - {"aslip_planner_ros"}


def _package_xml():
    return ET.parse(ROOT / "package.xml").getroot()


def test_package_xml_declares_every_import_of_the_installed_code():
    code = [*(ROOT / "aslip_planner_ros").rglob("*.py"), *(ROOT / "launch").glob("*.py")]
    code += [*(ROOT / "examples").glob("*.py")]
    declared = {e.text for e in _package_xml() if e.tag in ("exec_depend", "depend")}
    needed = {ROSDEP_KEYS.get(m, m) for m in _imports(code) - OPTIONAL}
    assert needed <= declared, sorted(needed - declared)
    assert "launch_ros" in needed and "casadi-pip" in needed  # the scan sees them


def test_the_planner_launch_file_takes_the_usual_arguments():
    tree = ast.parse((ROOT / "launch" / "planner.launch.py").read_text())
    declared = {
        node.args[0].value
        for node in ast.walk(tree)
        if isinstance(node, ast.Call) and getattr(node.func, "id", "") == "DeclareLaunchArgument"
    }
    usual = {"namespace", "node_name", "params_file", "use_sim_time", "log_level", "autostart"}
    assert usual <= declared, sorted(usual - declared)


def test_one_version_in_package_xml_setup_py_and_the_changelog():
    version = _package_xml().find("version").text
    setup = re.search(r'version="([^"]+)"', (ROOT / "setup.py").read_text()).group(1)
    changelog = (ROOT / "CHANGELOG.rst").read_text()
    first = re.search(r"^(\d+\.\d+\.\d+) \(", changelog, re.M).group(1)
    assert version == setup == first
    assert (ROOT.parent / "LICENSE").read_text().startswith("BSD 3-Clause License")


def test_the_rviz_and_foxglove_views_show_the_planners_view_topics():
    """The shipped RViz config and Foxglove layout subscribe the topics the
    planner draws on (msg_schemas), latched where RViz asks for a QoS, and
    setup.py installs both."""
    import json

    import yaml

    schemas = {
        yaml.safe_load(p.read_text())["name"]: yaml.safe_load(p.read_text())
        for p in (ROOT / "msg_schemas").glob("*.yaml")
    }
    rviz = yaml.safe_load((ROOT / "rviz" / "aslip_plan.rviz").read_text())
    displays = {d["Class"]: d for d in rviz["Visualization Manager"]["Displays"]}
    for cls, topic in (
        ("rviz_default_plugins/MarkerArray", "plan_markers"),
        ("rviz_default_plugins/Path", "plan_path"),
    ):
        shown = displays[cls]["Topic"]
        assert shown["Value"] == "/" + topic and topic in schemas
        assert schemas[topic]["qos"]["durability"] == "transient_local"
        assert shown["Durability Policy"] == "Transient Local"
    layout = json.loads((ROOT / "foxglove" / "aslip_plan_layout.json").read_text())
    three_d = next(v for k, v in layout["configById"].items() if k.startswith("3D!"))
    assert {"/plan_markers", "/plan_path"} <= set(three_d["topics"])
    setup = (ROOT / "setup.py").read_text()
    assert 'glob("rviz/*.rviz")' in setup and 'glob("foxglove/*.json")' in setup
