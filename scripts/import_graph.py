#!/usr/bin/env python3
"""The package's import graph, checked: no circle between its modules, each
folder importing only from the folders before it (docs/development.md,
"Package layout"), no ROS in core/, and no module of the nodes (node/) over
NODE_MODULE_LINES lines.

Every import counts: at module level, inside functions, and under
TYPE_CHECKING (a circle that only a TYPE_CHECKING guard breaks at run time
is still a circle of the design). Standard library only, so that it runs
anywhere:

    python scripts/import_graph.py            # the folders' table; exit 1 on a break
    python scripts/import_graph.py --modules  # every module's imports of the package
    python scripts/import_graph.py --sizes    # every module's lines, by folder
"""

from __future__ import annotations

import argparse
import ast
import sys
from dataclasses import dataclass, field
from pathlib import Path

PACKAGE = "aslip_planner_ros"
ROOT = Path(__file__).resolve().parent.parent / "aslip_planner_ros" / PACKAGE
# The folders in their order: each imports only from those before it (and
# from the package's top-level modules, which import nothing of it).
LAYERS = ("core", "world", "tools", "process", "node", "studies", "cli")
# Top-level names of ROS 2 libraries and interface packages: none in core/.
ROS_NAMES = (
    "rclpy",
    "rosidl",
    "rosbag2",
    "launch",
    "builtin_interfaces",
    "aslip_planner_interfaces",
)
ROS_SUFFIXES = ("_msgs", "_srvs", "_interfaces")
# The nodes only convert and call the core: each part a module of its own.
NODE_MODULE_LINES = 300


@dataclass
class Graph:
    modules: dict = field(default_factory=dict)  # dotted name -> Path
    edges: dict = field(default_factory=dict)  # dotted name -> {(imported module, line)}
    external: dict = field(default_factory=dict)  # dotted name -> {(top-level name, line)}


def module_name(path: Path, root: Path = ROOT) -> str:
    parts = path.relative_to(root.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def read_graph(root: Path = ROOT) -> Graph:
    graph = Graph()
    for path in sorted(root.rglob("*.py")):
        graph.modules[module_name(path, root)] = path
    for name, path in graph.modules.items():
        graph.edges[name], graph.external[name] = set(), set()
        is_package = path.name == "__init__.py"
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            for target in _targets(graph, name, is_package, node):
                if target.split(".")[0] == PACKAGE:
                    if target in graph.modules and target != name:
                        graph.edges[name].add((target, node.lineno))
                else:
                    graph.external[name].add((target.split(".")[0], node.lineno))
    return graph


def _targets(graph: Graph, name: str, is_package: bool, node) -> list[str]:
    """The modules an import statement names (a name imported from a package
    that is one of its modules counts as that module)."""
    if isinstance(node, ast.Import):
        return [alias.name for alias in node.names]
    if not isinstance(node, ast.ImportFrom):
        return []
    if node.level:
        base = name.split(".") if is_package else name.split(".")[:-1]
        base = base[: len(base) - node.level + 1]
        module = ".".join(base + ([node.module] if node.module else []))
    else:
        module = node.module or ""
    out = []
    for alias in node.names:
        sub = f"{module}.{alias.name}"
        out.append(sub if sub in graph.modules else module)
    return out


def circles(graph: Graph) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w, _ in graph.edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    sys.setrecursionlimit(max(10_000, sys.getrecursionlimit()))
    for v in graph.modules:
        if v not in index:
            visit(v)
    return found


def layer_of(module: str) -> int:
    """The folder's place in LAYERS; -1 for the package's top-level modules."""
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else -1


def upward_imports(graph: Graph) -> list[str]:
    return [
        f"{src} (line {line}) imports {dst}: {LAYERS[layer_of(dst)]}/ comes after "
        + (f"{LAYERS[layer_of(src)]}/" if layer_of(src) >= 0 else "the top level")
        for src, targets in sorted(graph.edges.items())
        for dst, line in sorted(targets)
        if layer_of(dst) > layer_of(src)
    ]


def ros_in_core(graph: Graph) -> list[str]:
    return [
        f"{src} (line {line}) imports {name}"
        for src, names in sorted(graph.external.items())
        if layer_of(src) == 0
        for name, line in sorted(names)
        if name in ROS_NAMES or name.endswith(ROS_SUFFIXES)
    ]


def lines_of(graph: Graph, module: str) -> int:
    return len(graph.modules[module].read_text().splitlines())


def long_node_modules(graph: Graph) -> list[str]:
    return [
        f"{m} has {n} lines (node/ modules: at most {NODE_MODULE_LINES})"
        for m in sorted(graph.modules)
        if layer_of(m) == LAYERS.index("node") and (n := lines_of(graph, m)) > NODE_MODULE_LINES
    ]


def problems(graph: Graph) -> list[str]:
    found = ["a circle among " + ", ".join(c) for c in circles(graph)]
    return found + upward_imports(graph) + ros_in_core(graph) + long_node_modules(graph)


def folder_table(graph: Graph) -> str:
    """Import statements between folders: row imports column."""
    names = ("(top)",) + LAYERS
    counts = [[0] * len(names) for _ in names]
    for src, targets in graph.edges.items():
        for dst, _ in targets:
            counts[layer_of(src) + 1][layer_of(dst) + 1] += 1
    rows = ["imports ->".ljust(10) + "".join(n.rjust(9) for n in names)]
    rows += [
        n.ljust(10) + "".join(str(c or ".").rjust(9) for c in row) for n, row in zip(names, counts)
    ]
    return "\n".join(rows)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--modules", action="store_true", help="list every module's imports")
    parser.add_argument("--sizes", action="store_true", help="list every module's lines")
    args = parser.parse_args(argv)
    graph = read_graph()
    n_edges = sum(len({d for d, _ in t}) for t in graph.edges.values())
    print(f"{len(graph.modules)} modules, {n_edges} imports between them")
    if args.modules:
        for src in sorted(graph.edges):
            print(f"{src}: " + ", ".join(sorted({d for d, _ in graph.edges[src]})))
    if args.sizes:
        for m in sorted(graph.modules):
            print(f"{lines_of(graph, m):6d}  {m}")
    print(folder_table(graph))
    found = problems(graph)
    for text in found:
        print("BROKEN:", text)
    ok = "no circle, no upward import, no ROS in core/, no node/ module over 300 lines"
    print(ok if not found else f"{len(found)} broken")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main())
