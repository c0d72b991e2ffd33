#!/usr/bin/env python3
"""Compares two packetgrid output folders: timeseries.csv and scenario.resolved.toml byte
for byte (the resolved file's first line names the source path and may differ), summary.json
value for value with the wall-clock keys left out. Exit 0 when they agree, 1 with the first
differences otherwise.

    tools/compare_runs.py OLD_DIR NEW_DIR
"""
import json
import sys
from pathlib import Path

# The only values that may differ between two runs of one scenario and seed. Of a sharded
# run's aggregator: its step times; what it took in from the broker, which holds the shards'
# reports sent again each second while a step waits (late and duplicate ones among them, as
# many as the wall clock makes); and the broker's address (a free port). What it sent (its
# states and cutoffs, messages_out and bytes_out) is compared.
WALL_CLOCK = {
    ("wall_s",), ("burn_in_wall_s",), ("mpc", "solve_ms_median"), ("mpc", "solve_ms_max"),
    ("net", "wall_s"), ("net", "request_to_grant_p50_ms"), ("net", "request_to_grant_p99_ms"),
    ("net", "server_decision_p50_ms"), ("net", "server_decision_p99_ms"),
    ("net", "aggregator", "step_completion_p50_ms"), ("net", "aggregator", "step_completion_p99_ms"),
    ("net", "aggregator", "broker_late"), ("net", "aggregator", "broker_duplicates"),
    ("net", "aggregator", "broker", "messages_in"), ("net", "aggregator", "broker", "bytes_in"),
    ("net", "aggregator", "broker", "url"),
}


def strip(j, path=()):
    if isinstance(j, dict):
        return {k: strip(v, path + (k,)) for k, v in j.items() if path + (k,) not in WALL_CLOCK}
    if isinstance(j, list):
        return [strip(v, path) for v in j]
    return j


def diff(a, b, path="", out=None):
    out = [] if out is None else out
    if type(a) != type(b):
        out.append(f"{path}: {a!r} != {b!r}")
    elif isinstance(a, dict):
        if list(a) != list(b):
            out.append(f"{path}: keys {list(a)} != {list(b)}")
        for k in a:
            if k in b:
                diff(a[k], b[k], f"{path}.{k}", out)
    elif isinstance(a, list):
        if len(a) != len(b):
            out.append(f"{path}: {len(a)} entries != {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            diff(x, y, f"{path}[{i}]", out)
    elif a != b:
        out.append(f"{path}: {a!r} != {b!r}")
    return out


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    old, new = Path(sys.argv[1]), Path(sys.argv[2])
    problems = []
    if (old / "timeseries.csv").read_bytes() != (new / "timeseries.csv").read_bytes():
        problems.append("timeseries.csv differs")
    ro = (old / "scenario.resolved.toml").read_text().split("\n", 1)[1]
    rn = (new / "scenario.resolved.toml").read_text().split("\n", 1)[1]
    if ro != rn:
        problems.append("scenario.resolved.toml differs (beyond its first line)")
    so = strip(json.loads((old / "summary.json").read_text()))
    sn = strip(json.loads((new / "summary.json").read_text()))
    problems += ["summary.json " + d for d in diff(so, sn)]
    for p in problems[:20]:
        print(p)
    print(f"{old} vs {new}: {'identical' if not problems else f'{len(problems)} differences'}")
    sys.exit(1 if problems else 0)


if __name__ == "__main__":
    main()
