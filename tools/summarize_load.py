#!/usr/bin/env python3
"""Medians of bench/vpp_load_secure.sh's runs, as a Markdown table with each configuration's
throughput against plaintext's (docs/benchmarks.md, "The secure server under load")."""
import json
import statistics
import sys
from collections import defaultdict


def main(path):
    runs = defaultdict(list)
    for line in open(path):
        parts = line.split(" ", 2)
        if len(parts) == 3 and parts[2].startswith("{"):
            runs[(parts[0], parts[1])].append(json.loads(parts[2]))
    loads = sorted({load for _, load in runs})
    print("| load | configuration | decided/s (median of %s) | vs plain | p50 / p99 / p99.9 ms |"
          % "/".join(str(len(v)) for v in list(runs.values())[:1]))
    print("| --- | --- | --- | --- | --- |")
    for load in loads:
        plain = statistics.median(r["decided_per_s"] for r in runs[("plain", load)])
        for config in ("plain", "tls", "state", "tls+state"):
            rs = runs.get((config, load))
            if not rs:
                continue
            med = lambda k: statistics.median(r[k] for r in rs)
            rate = med("decided_per_s")
            print("| %s | %s | %.0f | %.0f %% | %.3f / %.3f / %.3f |" % (
                load, config, rate, 100.0 * rate / plain, med("latency_p50_ms"),
                med("latency_p99_ms"), med("latency_p999_ms")))


if __name__ == "__main__":
    main(sys.argv[1])
