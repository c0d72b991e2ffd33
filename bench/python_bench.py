#!/usr/bin/python3
"""The Python front's overheads, each against its C++ counterpart measured in the same run.

1. packetgrid.run() of paper-agc against `packetgrid run paper-agc --quiet --no-figures`
   (the CLI's process wall time, start-up and file writing included), alternated.
2. packetgrid.Fleet.step() on 9,500 water heaters and 500 batteries against fleet_bench's
   BM_FleetVppStep10k (the same fleet, one hour of steps after a 15-minute burn-in).
3. With --parallel: two runs in two Python threads against one run, and against two CLI
   processes side by side (what the machine itself allows two runs at once): the GIL is
   released if the threads' pair costs what the processes' pair costs. Also the time from
   Ctrl-C (SIGINT) to KeyboardInterrupt in a run.
   (These were timed tests once; tests/python checks the same by observation only.)

    PYTHONPATH=build/python /usr/bin/python3 bench/python_bench.py [--reps 5] [--parallel]
Results go in docs/benchmarks.md.
"""

import argparse
import json
import os
import pathlib
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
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


def pair_of_threads_s(sc):
    threads = [threading.Thread(target=packetgrid.run, args=(sc,), kwargs={"threads": 1})
               for _ in range(2)]
    start = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    return time.perf_counter() - start


def pair_of_processes_s(tmp):
    cmd = [BIN / "packetgrid", "run", ROOT / "scenarios" / "paper-agc.toml", "--set",
           "duration_s=1800", "--quiet", "--no-figures", "--threads", "1"]
    start = time.perf_counter()
    procs = [subprocess.Popen([*cmd, "--out", f"{tmp}/p{i}"]) for i in range(2)]
    for p in procs:
        p.wait()
    return time.perf_counter() - start


def parallel_runs(reps):
    """One run, two in two threads, two CLI processes side by side: paper-agc, 30 minutes."""
    sc = packetgrid.load_scenario(ROOT / "scenarios" / "paper-agc.toml", set={"duration_s": 1800})
    packetgrid.run(sc, threads=1)  # warm the caches and the page cache
    one, threads, procs = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(reps):
            start = time.perf_counter()
            packetgrid.run(sc, threads=1)
            one.append(time.perf_counter() - start)
            threads.append(pair_of_threads_s(sc))
            procs.append(pair_of_processes_s(tmp))
    o, t, p = (statistics.median(x) for x in (one, threads, procs))
    print(f"paper-agc 30 min, 1 thread, {reps} reps (medians): one run {o:.3f} s; two in two "
          f"threads {t:.3f} s ({t / o:.2f}x one); two CLI processes {p:.3f} s ({p / o:.2f}x "
          f"one); threads against processes {t / p:.2f}")


def interrupt_latency(reps):
    """SIGINT once a run's burn-in has started, to the KeyboardInterrupt, in a child."""
    code = ("import packetgrid, sys, time\n"
            f"sc = packetgrid.load_scenario({str(ROOT / 'scenarios' / 'paper-agc.toml')!r})\n"
            "try:\n"
            "    packetgrid.run(sc, threads=1, progress=True)\n"
            "except KeyboardInterrupt:\n"
            "    print(time.monotonic(), flush=True)\n")
    took = []
    for _ in range(reps):
        p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        for line in p.stderr:
            if "burn-in of vpp" in line:
                break
        sent = time.monotonic()
        p.send_signal(signal.SIGINT)
        out, _ = p.communicate()
        took.append(float(out.strip()) - sent)
    print(f"Ctrl-C to KeyboardInterrupt in a run, {reps} reps: median "
          f"{1e3 * statistics.median(took):.0f} ms (max {1e3 * max(took):.0f} ms)")


def main():
    a = argparse.ArgumentParser(description=__doc__)
    a.add_argument("--reps", type=int, default=5)
    a.add_argument("--parallel", action="store_true",
                   help="only the parallel runs and the Ctrl-C latency")
    args = a.parse_args()
    print(f"packetgrid {packetgrid.__version__}, {os.cpu_count()} cores, "
          f"{time.strftime('%Y-%m-%d %H:%M')}")
    if args.parallel:
        parallel_runs(args.reps)
        interrupt_latency(args.reps)
        return
    run_overhead(args.reps, threads=2)
    print(f"Fleet.step() on one battery (the call itself): {call_overhead():.2f} us")
    for threads in (1, 2):
        fleet_overhead(args.reps, threads)


if __name__ == "__main__":
    main()
