"""Dump a node's parameters as a params file, from another process (what
`ros2 param dump` does, for machines without the ros2 command line).

    python -m aslip_planner_ros.node.param_dump /robot1/aslip_planner [--output FILE]

It asks list_parameters for every name, then get_parameters for all of them
in one request, as `ros2 param dump` does, and writes the YAML that
`--params-file` reads back (dotted names nested). A name without a leading
slash is relative to this client's namespace. Exit status 0 when every node
answered a value for every listed parameter, 1 otherwise (why, on stderr).
"""

from __future__ import annotations

import argparse
import sys

from rcl_interfaces.srv import GetParameters, ListParameters

TIMEOUT_S = 10.0


class DumpError(RuntimeError):
    pass


def dump_parameters(node, target: str, timeout_s: float = TIMEOUT_S) -> dict:
    """{name: value} of every parameter target lists; DumpError unless it
    answers in time and a value for each (a parameter without one makes
    GetParameters answer nothing at all)."""
    from rclpy.parameter import parameter_value_to_python

    target = target.rstrip("/")
    listing = node.create_client(ListParameters, f"{target}/list_parameters")
    getting = node.create_client(GetParameters, f"{target}/get_parameters")
    try:
        for client in (listing, getting):
            if not client.wait_for_service(timeout_sec=timeout_s):
                raise DumpError(f"{target}: no parameter services in {timeout_s:.0f} s")
        names = list(_call(listing, ListParameters.Request(), timeout_s).result.names)
        values = _call(getting, GetParameters.Request(names=names), timeout_s).values
        if len(values) != len(names):
            raise DumpError(
                f"{target}: {len(values)} values answered for {len(names)} listed parameters"
            )
        return {n: parameter_value_to_python(v) for n, v in zip(names, values)}
    finally:
        node.destroy_client(listing)
        node.destroy_client(getting)


def params_file(dumps: dict) -> dict:
    """{fully qualified node: {ros__parameters: nested}}: the layout of a
    params file (a dotted name is a nested key, as `ros2 param dump` writes)."""
    out = {}
    for target, values in dumps.items():
        nested: dict = {}
        for name in sorted(values):
            *groups, leaf = name.split(".")
            level = nested
            for group in groups:
                level = level.setdefault(group, {})
            level[leaf] = values[name]
        out[target] = {"ros__parameters": nested}
    return out


# Each query is asked up to this many times within its timeout: a reply sent
# before DDS has matched this new client's reply reader is lost, though the
# service was found (a fresh-clone run lost one list_parameters so, in 30 s).
# Both queries only read, so asking again is safe.
TRIES = 4


def _call(client, request, timeout_s: float):
    from .spinning import call_service

    for _ in range(TRIES):
        try:
            return call_service(client, request, timeout_s / TRIES)
        except TimeoutError:
            continue  # asked again: the reply may have gone to an unmatched reader
    raise DumpError(f"{client.srv_name}: no answer in {TRIES} tries over {timeout_s:.0f} s")


def main(argv=None) -> int:
    import yaml
    from rclpy.utilities import remove_ros_args

    from .spinning import tool_node

    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("nodes", nargs="+", help="node names, e.g. /robot1/aslip_planner")
    parser.add_argument("--output", help="params file to write (default: standard output)")
    parser.add_argument("--timeout", type=float, default=TIMEOUT_S, help="[s] per node")
    args = sys.argv if argv is None else ["param_dump", *argv]
    ns = parser.parse_args(remove_ros_args(args)[1:])
    dumps, code = {}, 0
    with tool_node("aslip_param_dump", args) as node:
        here = node.get_namespace().rstrip("/")
        for target in ns.nodes:
            full = target if target.startswith("/") else f"{here}/{target}"
            try:
                dumps[full.rstrip("/")] = dump_parameters(node, target, ns.timeout)
            except DumpError as exc:
                print(f"param_dump: {exc}", file=sys.stderr)
                code = 1
    text = yaml.safe_dump(params_file(dumps), sort_keys=False, default_flow_style=None)
    if ns.output:
        with open(ns.output, "w") as f:
            f.write(text)
    else:
        sys.stdout.write(text)
    return code


if __name__ == "__main__":
    sys.exit(main())
