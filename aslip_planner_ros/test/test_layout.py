"""The package's layout holds: no import circle, no folder importing from one
after it, no ROS in core/, no node/ module over 300 lines
(scripts/import_graph.py), and the NLP's declared
needs (core/nlp/spec.py) met by the config and by every plan method."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

from aslip_planner_ros.core.config import PlannerConfig
from aslip_planner_ros.core.methods import METHODS
from aslip_planner_ros.core.nlp.spec import NlpConfig, NlpMethod

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "import_graph.py"


@pytest.fixture(scope="module")
def import_graph():
    spec = importlib.util.spec_from_file_location("import_graph", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    sys.modules["import_graph"] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop("import_graph", None)


def test_the_package_has_no_circle_no_upward_import_and_no_ros_in_core(import_graph):
    graph = import_graph.read_graph()
    assert "aslip_planner_ros.core.nlp.problem" in graph.modules
    assert any(
        d.startswith("aslip_planner_ros.core")
        for d, _ in graph.edges["aslip_planner_ros.node.planner.serving"]
    )
    assert import_graph.problems(graph) == []


def test_the_checker_finds_each_kind_of_break(import_graph, tmp_path):
    pkg = tmp_path / "aslip_planner_ros"
    files = {
        "__init__.py": "",
        "core/__init__.py": "",
        "core/a.py": "from .b import x\nimport rclpy\n",
        "core/b.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .a import y\n",
        "core/c.py": "def f():\n    from ..node import n\n",
        "node/__init__.py": "",
        "node/n.py": "from ..core import a\n",
    }
    for name, text in files.items():
        (pkg / name).parent.mkdir(parents=True, exist_ok=True)
        (pkg / name).write_text(text)
    found = import_graph.problems(import_graph.read_graph(pkg))
    assert any("circle" in t and "core.a" in t and "core.b" in t for t in found), found
    assert any("core.c" in t and "imports aslip_planner_ros.node" in t for t in found), found
    assert any("core.a" in t and "imports rclpy" in t for t in found), found
    assert len(found) == 3, found
    (pkg / "node/n.py").write_text("from ..core import a\n" + "x = 1\n" * 300)
    found = import_graph.problems(import_graph.read_graph(pkg))
    assert any("node.n has 301 lines" in t for t in found), found


def _declared(protocol) -> set[str]:
    names = set(protocol.__annotations__)
    names |= {n for n in vars(protocol) if not n.startswith("_")}
    return names


def test_the_config_and_every_method_meet_what_the_nlp_reads():
    config = PlannerConfig()
    for name in _declared(NlpConfig):
        assert hasattr(config, name), name
    for method in METHODS.values():
        for name in _declared(NlpMethod):
            assert callable(getattr(method, name)) or name == "name", (method, name)
