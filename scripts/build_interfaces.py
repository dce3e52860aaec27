"""Build the interface package aslip_planner_interfaces into a virtual environment.

The environment's ROS 2 wheels make it a ROS install prefix (share/*/cmake,
lib/, include/), so a plain CMake configure/build/install with the prefix set to
it makes the generated Python types importable with no extra environment.
Rebuilds only when an interface file or the pinned versions change.

Usage: python scripts/build_interfaces.py   (with the venv's interpreter)
"""

from __future__ import annotations

import hashlib
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "aslip_planner_interfaces"
PREFIX = Path(sys.prefix)
BUILD = PREFIX / ".aslip-interfaces-build"
STAMP = PREFIX / ".aslip-interfaces-built"
# Include directories of the machine the wheels were built on, named by their
# *_rosidl_generator_pyExport.cmake files; CMake refuses targets whose include
# directories do not exist.
WHEEL_PYTHON_INCLUDE = "/opt/python/cp311-cp311/include/python3.11"
WHEEL_NUMPY_INCLUDE = "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include"


def fingerprint() -> str:
    h = hashlib.sha256()
    files = sorted(p for p in PACKAGE.rglob("*") if p.is_file())
    for path in [*files, ROOT / "constraints.txt"]:
        h.update(str(path.relative_to(ROOT)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def fix_wheel_include_paths() -> int:
    import numpy

    here = {WHEEL_PYTHON_INCLUDE: sysconfig.get_paths()["include"]}
    here[WHEEL_NUMPY_INCLUDE] = numpy.get_include()
    fixed = 0
    for path in (PREFIX / "share").glob("*/cmake/*_rosidl_generator_pyExport.cmake"):
        text = path.read_text()
        new = text
        for theirs, ours in here.items():
            new = new.replace(theirs, ours)
        if new != text:
            path.write_text(new)
            fixed += 1
    return fixed


def build() -> None:
    t0 = time.monotonic()
    run = lambda *cmd: subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)  # noqa: E731
    run(
        "cmake",
        "-S",
        str(PACKAGE),
        "-B",
        str(BUILD),
        f"-DCMAKE_INSTALL_PREFIX={PREFIX}",
        f"-DCMAKE_PREFIX_PATH={PREFIX}",
        f"-DPython3_EXECUTABLE={sys.executable}",
        "-DBUILD_TESTING=OFF",
    )
    run("cmake", "--build", str(BUILD), "--parallel", "2")
    run("cmake", "--install", str(BUILD))
    print(f"built {PACKAGE.name} into {PREFIX} in {time.monotonic() - t0:.0f} s", file=sys.stderr)


def main() -> int:
    want = fingerprint()
    if STAMP.exists() and STAMP.read_text() == want:
        return 0
    fixed = fix_wheel_include_paths()
    if fixed:
        print(f"fixed the include paths of {fixed} wheel cmake files", file=sys.stderr)
    build()
    STAMP.write_text(want)
    return 0


if __name__ == "__main__":
    sys.exit(main())
