#!/usr/bin/python3
"""How long does the battery last under the energy-aware MPC? A sweep of paper-mpc.

Sweeps the MPC's horizon (mpc.horizon_steps, one step a minute) and the grid battery's
energy (vpp[0].capacity_mwh) in paper-mpc, the paper's second experiment, and plots the
battery's first saturation against both, and each run's wall time. A run whose battery never
saturates is drawn at the run's end (75 min), hollow. Writes sweep.csv and, with matplotlib
(Debian: python3-matplotlib), mpc_sweep.png into --out.

    PYTHONPATH=build/python /usr/bin/python3 examples/mpc_sweep.py --out out/mpc-sweep
"""

import argparse
import csv
import os
import pathlib
import sys
import time

import packetgrid

ROOT = pathlib.Path(__file__).resolve().parents[1]


def parse_args():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--scenario", default=str(ROOT / "scenarios" / "paper-mpc.toml"))
    p.add_argument("--horizons", default="5,10,25,40", help="mpc.horizon_steps values")
    p.add_argument("--capacities", default="30,45,60", help="battery energies, MWh")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="runs at a time")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="an override for every run (e.g. duration_s=1800)")
    p.add_argument("--out", default="out/mpc-sweep", help="folder for sweep.csv and the figure")
    return p.parse_args()


def plot(rows, horizons, capacities, duration_min, path):
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not found (Debian: python3-matplotlib); no figure", file=sys.stderr)
        return False
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for cap in capacities:
        runs = [r for r in rows if r["vpp[0].capacity_mwh"] == cap]
        minutes = [r["first_saturation_min"] for r in runs]
        line, = ax1.plot(horizons, [m if m is not None else duration_min for m in minutes],
                         marker="o", label=f"{cap:g} MWh")
        never = [(h, duration_min) for h, m in zip(horizons, minutes) if m is None]
        if never:
            ax1.plot(*zip(*never), "o", markerfacecolor="white", color=line.get_color())
        ax2.plot(horizons, [r["wall_s"] for r in runs], marker="s", label=f"{cap:g} MWh")
    ax1.axhline(duration_min, color="grey", lw=0.8, ls=":")
    ax1.set(xlabel="MPC horizon (steps of 60 s)", ylabel="battery's first saturation (min)",
            title="Battery saturation under the energy-aware MPC")
    ax2.set(xlabel="MPC horizon (steps of 60 s)", ylabel="wall time of the run (s)",
            title="Cost of the run")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
        ax.legend(title="battery energy")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return True


def main():
    a = parse_args()
    horizons = [int(x) for x in a.horizons.split(",")]
    capacities = [float(x) for x in a.capacities.split(",")]
    base = packetgrid.load_scenario(a.scenario, set=dict(s.split("=", 1) for s in a.set))
    n = len(horizons) * len(capacities)
    print(f"{n} runs of {base.name} ({base.duration_s / 60:g} min each), {a.workers} at a time",
          file=sys.stderr)
    start = time.perf_counter()
    rows = packetgrid.sweep(base, {"mpc.horizon_steps": horizons, "vpp[0].capacity_mwh": capacities},
                            workers=a.workers)
    total_s = time.perf_counter() - start
    for r in rows:
        first = r["vpp.battery.first_saturation_s"]
        r["first_saturation_min"] = None if first is None else first / 60
    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    cols = ["mpc.horizon_steps", "vpp[0].capacity_mwh", "first_saturation_min",
            "vpp.battery.soc_end", "vpp.battery.tracking_rmse_mw", "frequency.max_abs_dev_hz",
            "wall_s"]
    with open(out / "sweep.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in rows:
            w.writerow(["" if r[c] is None else r[c] for c in cols])
    print(f"{'horizon':>8} {'MWh':>6} {'first saturation':>17} {'wall':>7}")
    for r in rows:
        m = r["first_saturation_min"]
        sat = "never" if m is None else f"{m:.1f} min"
        print(f"{r['mpc.horizon_steps']:>8} {r['vpp[0].capacity_mwh']:>6g} {sat:>17} {r['wall_s']:>6.2f}s")
    print(f"sweep: {n} runs in {total_s:.1f} s; {out / 'sweep.csv'}", file=sys.stderr)
    if plot(rows, horizons, capacities, base.duration_s / 60, out / "mpc_sweep.png"):
        print(f"figure: {out / 'mpc_sweep.png'}", file=sys.stderr)


if __name__ == "__main__":
    try:
        main()
    except (packetgrid.ScenarioError, packetgrid.IoError) as e:
        sys.exit(f"error: {e}")
