#!/usr/bin/python3
"""The Python front's overheads, each against its C++ counterpart measured in the same run.

1. packetgrid.run() of paper-agc against `packetgrid run paper-agc --quiet --no-figures`
   (the CLI's process wall time, start-up and file writing included), alternated.
2. packetgrid.Fleet.step() on 9,500 water heaters and 500 batteries against fleet_bench's
   BM_FleetVppStep10k (the same fleet, one hour of steps after a 15-minute burn-in).

    PYTHONPATH=build/python /usr/bin/python3 bench/python_bench.py [--reps 5]
Results go in docs/benchmarks.md.
"""

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import tempfile
import time

import packetgrid

ROOT = pathlib.Path(__file__).resolve().parents[1]
BIN = ROOT / "build" / "bin"


def run_overhead(reps, threads):
    scenario = ROOT / "scenarios" / "paper-agc.toml"
    cli, py = [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(reps):
            start = time.perf_counter()
            subprocess.run([BIN / "packetgrid", "run", scenario, "--out", f"{tmp}/cli{i}",
                            "--quiet", "--no-figures", "--threads", str(threads)], check=True)
            cli.append(time.perf_counter() - start)
            start = time.perf_counter()
            result = packetgrid.run(scenario, threads=threads)  # loading the scenario included
            py.append(time.perf_counter() - start)
    c, p = statistics.median(cli), statistics.median(py)
    print(f"run() of paper-agc, {threads} threads, {reps} runs each: CLI median {c:.3f} s "
          f"({min(cli):.3f}-{max(cli):.3f}), Python median {p:.3f} s ({min(py):.3f}-{max(py):.3f}): "
          f"ratio {p / c:.3f}; engine wall_s {result.summary['wall_s']:.3f} s")


def call_overhead(calls=20000):
    """The fixed cost of a call: Fleet.step() on a fleet of one battery."""
    fleet = packetgrid.Fleet({"burn_in_h": 0.0, "devices": [{"type": "battery", "count": 1}]},
                             threads=1)
    fleet.step(0.0)
    start = time.perf_counter()
    for _ in range(calls):
        fleet.step(0.0)
    return (time.perf_counter() - start) / calls * 1e6


def python_steps_us(spec, threads, steps):
    fleet = packetgrid.Fleet(spec, seed=1, threads=threads)
    fleet.burn_in()
    step = fleet.step
    start = time.perf_counter()
    for _ in range(steps):
        step(0.0)
    return (time.perf_counter() - start) / steps * 1e6


def cpp_steps_us(threads):
    out = subprocess.run([BIN / "fleet_bench", f"--benchmark_filter=BM_FleetVppStep10k/{threads}/",
                          "--benchmark_format=json"], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)["benchmarks"][0]["real_time"]


def fleet_overhead(pairs, threads, steps=1800):
    """C++ and Python in alternation, pair by pair: this machine's speed drifts by tens of
    percent over minutes, and a process may land in a mode about 1.45x slower than the
    last (the same C++ benchmark, run four times in a row: 115, 122, 167, 173 us), so the
    pairs' ratios and the two sides' fastest runs are both given."""
    spec = {"burn_in_h": 0.25, "devices": [{"type": "water_heater", "count": 9500},
                                          {"type": "battery", "count": 500}]}
    cpp, py = [], []
    for _ in range(pairs):
        cpp.append(cpp_steps_us(threads))
        py.append(python_steps_us(spec, threads, steps))
    ratios = sorted(p / c for p, c in zip(py, cpp))
    print(f"Fleet.step(), 10,000 devices, {threads} thread(s), {pairs} pairs: C++ "
          f"{statistics.median(cpp):.1f} us ({min(cpp):.1f}-{max(cpp):.1f}), Python "
          f"{statistics.median(py):.1f} us ({min(py):.1f}-{max(py):.1f}); ratio of each pair "
          f"median {statistics.median(ratios):.3f} ({ratios[0]:.3f}-{ratios[-1]:.3f}); "
          f"fastest against fastest {min(py) / min(cpp):.3f}")


def main():
    a = argparse.ArgumentParser(description=__doc__)
    a.add_argument("--reps", type=int, default=5)
    args = a.parse_args()
    print(f"packetgrid {packetgrid.__version__}, {os.cpu_count()} cores, "
          f"{time.strftime('%Y-%m-%d %H:%M')}")
    run_overhead(args.reps, threads=2)
    print(f"Fleet.step() on one battery (the call itself): {call_overhead():.2f} us")
    for threads in (1, 2):
        fleet_overhead(args.reps, threads)


if __name__ == "__main__":
    main()
