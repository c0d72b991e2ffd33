"""Runs in Python threads go in parallel: the GIL is released while the engine runs.

CTest runs this file on its own (RUN_SERIAL): it compares wall times, so nothing else may
share the machine's cores with it.
"""

import os
import threading
import time

import pytest

import packetgrid
from conftest import SOURCE_DIR

SHORT = {"duration_s": 1800}  # about 2.5 s a run on one thread


@pytest.mark.skipif((os.cpu_count() or 1) < 2, reason="needs two cores")
def test_two_runs_in_two_threads_take_less_than_1_6_times_one():
    sc = packetgrid.load_scenario(SOURCE_DIR / "scenarios" / "paper-agc.toml", set=SHORT)
    packetgrid.run(sc, threads=1)  # warm the caches and the page cache
    start = time.perf_counter()
    one = packetgrid.run(sc, threads=1)
    single_s = time.perf_counter() - start
    results = [None, None]

    def go(i):
        results[i] = packetgrid.run(sc, threads=1)

    threads = [threading.Thread(target=go, args=(i,)) for i in range(2)]
    start = time.perf_counter()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    pair_s = time.perf_counter() - start
    # Serialized by a held GIL the pair would take 2x; in parallel about 1x plus the memory
    # bandwidth the two share. 1.6x is the bar.
    assert pair_s < 1.6 * single_s, f"two runs {pair_s:.2f} s, one {single_s:.2f} s"
    assert results[0].summary["vpp"] == results[1].summary["vpp"] == one.summary["vpp"]
