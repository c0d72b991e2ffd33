"""Shared fixtures of the Python front's tests: the source tree, the CLI, the shared cases.

CTest runs these with PYTHONPATH=build/python and PACKETGRID_CLI set (tests/CMakeLists.txt).
"""

import csv
import os
import pathlib
import subprocess

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[2]


def cli_path():
    return os.environ.get("PACKETGRID_CLI", str(SOURCE_DIR / "build" / "bin" / "packetgrid"))


def shared_cases():
    """The shared test cases: PACKETGRID_SHARED_CASES, or shared/cases above the source tree."""
    env = os.environ.get("PACKETGRID_SHARED_CASES")
    if env:
        return pathlib.Path(env)
    for d in [SOURCE_DIR, *SOURCE_DIR.parents]:
        if (d / "shared" / "cases" / "matpower").is_dir():
            return d / "shared" / "cases"
    if os.environ.get("PACKETGRID_REQUIRE_CASES"):
        raise RuntimeError("the shared test cases are not found (PACKETGRID_SHARED_CASES)")
    return None


def run_cli(*args, check=True):
    """Runs the packetgrid CLI; returns the CompletedProcess (text)."""
    p = subprocess.run([cli_path(), *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"packetgrid {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}")
    return p


def read_csv_columns(path):
    """timeseries.csv as {column: list of numbers}, each parsed as Python parses a number
    (int for a count column, float otherwise)."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header, data = rows[0], rows[1:]
    cols = {}
    for i, name in enumerate(header):
        text = [r[i] for r in data]
        is_int = bool(text) and "." not in text[0]
        cols[name] = [int(x) if is_int else float(x) for x in text]
    return cols


def without_wall_clock(node):
    """A summary without its wall-clock figures (wall_s, burn_in_wall_s, the MPC's solve_ms_*),
    which no two runs share."""
    if isinstance(node, dict):
        return {
            k: without_wall_clock(v)
            for k, v in node.items()
            if "wall" not in k and not k.startswith("solve_ms")
        }
    if isinstance(node, list):
        return [without_wall_clock(v) for v in node]
    return node
