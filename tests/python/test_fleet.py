"""Fleet: the engine's fleet, stepped from Python."""

import numpy as np
import pytest

import packetgrid
from conftest import SOURCE_DIR

# fleet-tracking made small: 2,000 water heaters and 100 batteries, a 2 h burn-in, the first
# 20 minutes of its reference (the step down at 3 min and the ramp to -3.5 MW).
SMALL = {"duration_s": 1200, "vpp[0].burn_in_h": 2.0, "vpp[0].devices[0].count": 2000,
         "vpp[0].devices[1].count": 100}


def test_the_steppable_fleet_reproduces_the_engines_trace():
    sc = packetgrid.load_scenario(SOURCE_DIR / "scenarios" / "fleet-tracking.toml", set=SMALL)
    run = packetgrid.run(sc, threads=2).timeseries
    fleet = packetgrid.Fleet(sc, threads=1)  # a different thread count: the same fleet
    assert fleet.devices == 2100 and fleet.period_s == 2.0
    fields = ["p_mw", "p_ref_mw", "p_total_mw", "soc", "e_mwh", "p_ch_max_mw", "p_dis_max_mw"]
    counts = ["requests", "grants", "devices_on", "opted_out", "qos_violations"]
    got = {k: [] for k in fields + counts}
    while fleet.t_s < sc.duration_s:
        report = fleet.step(fleet.reference(fleet.t_s))
        for k in got:
            got[k].append(getattr(report, k))
    for k in fields:
        # The CSV holds 6 decimals: an exact reproduction is within half of the last one.
        assert np.max(np.abs(np.array(got[k]) - run[f"vpp_pem_{k}"])) <= 5e-7 + 1e-12, k
    for k in counts:
        assert np.array_equal(np.array(got[k]), run[f"vpp_pem_{k}"]), k
    # It went down with the reference (-3.5 MW, sized for a fleet five times this one) as
    # far as its 2,100 devices reach.
    assert min(got["p_ref_mw"]) == -3.5 and min(got["p_mw"]) < -0.8


def test_a_fleet_from_a_dict_and_its_report():
    spec = {"burn_in_h": 0.5, "devices": [{"type": "water_heater", "count": 500}],
            "coordinator": {"rule": "predictive"}}
    a, b = packetgrid.Fleet(spec, seed=7), packetgrid.Fleet(spec, seed=7)
    ra, rb = a.step(0.1), b.step(0.1)
    assert ra.as_dict() == rb.as_dict()  # the same seed, the same fleet
    assert ra.p_ref_mw == 0.1 and 0.0 <= ra.soc <= 1.0 and a.t_s == 2.0
    assert packetgrid.Fleet(spec, seed=8).step(0.1).as_dict() != ra.as_dict()
    assert set(ra.as_dict()) >= {"p_mw", "e_mwh", "p_ch_max_mw", "ramp_dis_mw_per_s"}


def test_bad_input_raises_naming_it():
    with pytest.raises(packetgrid.ScenarioError, match=r"vpp\[0\]\.devices\[0\]\.count") as e:
        packetgrid.Fleet({"devices": [{"type": "water_heater", "count": -3}]})
    assert e.value.key == "count"
    with pytest.raises(packetgrid.ScenarioError, match="unknown key 'colour'"):
        packetgrid.Fleet({"colour": "blue", "devices": [{"type": "battery", "count": 1}]})
    fleet = packetgrid.Fleet({"burn_in_h": 0.0, "devices": [{"type": "battery", "count": 10}]})
    with pytest.raises(TypeError, match="p_ref_mw"):
        fleet.step("1.0")
    with pytest.raises(packetgrid.ScenarioError, match="p_ref_mw"):
        fleet.step(float("nan"))
    sc = packetgrid.load_scenario(SOURCE_DIR / "scenarios" / "paper-agc.toml")
    with pytest.raises(packetgrid.ScenarioError, match="not a fleet") as e:
        packetgrid.Fleet(sc, vpp="battery")
    assert e.value.key is None  # the facts are None where the message has none


def test_bad_references_are_refused_naming_them():
    """The hostile probe's Fleet.step took 1e308 and True: a bool is not a number of MW, and
    a reference is finite and within the +-1e5 MW the VPP server's API holds one to."""
    fleet = packetgrid.Fleet({"burn_in_h": 0.0, "devices": [{"type": "battery", "count": 10}]})
    for bad in (True, False, np.bool_(True)):
        with pytest.raises(TypeError, match="p_ref_mw"):
            fleet.step(bad)
    for bad in (1e308, -1e308, 1e5 * (1 + 1e-15), float("inf"), -float("inf")):
        with pytest.raises(packetgrid.ScenarioError, match=r"p_ref_mw.*within \[-100000, 100000\]"):
            fleet.step(bad)
    assert fleet.t_s == 0.0  # nothing refused was stepped
    for good in (1e5, -1e5, 0, np.float64(0.5), np.int64(-2)):
        assert fleet.step(good).p_ref_mw == float(good)
    assert fleet.t_s == 10.0


def test_a_fleet_stepped_from_two_threads_steps_in_some_serial_order():
    """The hostile probe stepped one Fleet from two threads: 181-196 of 200 reports were
    unlike any serial order. Every use holds the fleet's lock now, so with one reference for
    every step (any serial order then gives the same 200 reports) the two threads' reports
    are exactly a serial twin's, the burn-in (at the first step of both) run once."""
    import threading

    spec = {"burn_in_h": 0.5, "devices": [{"type": "water_heater", "count": 3000},
                                          {"type": "battery", "count": 300}]}
    twin = packetgrid.Fleet(spec, seed=11, threads=1)
    serial = [twin.step(0.3).as_dict() for _ in range(200)]
    fleet = packetgrid.Fleet(spec, seed=11, threads=1)
    start = threading.Barrier(2)
    got, failures = [[], []], []

    def stepper(k):
        try:
            start.wait()
            for _ in range(100):
                got[k].append(fleet.step(0.3).as_dict())
        except BaseException as e:  # noqa: BLE001 (reported below, with the thread's name)
            failures.append(f"thread {k}: {e!r}")

    threads = [threading.Thread(target=stepper, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert failures == []
    key = lambda d: sorted(d.items())  # noqa: E731
    assert sorted(map(key, got[0] + got[1])) == sorted(map(key, serial))
    # Each thread's reports come in the serial order's order, and the fleet ends as the twin.
    position = {tuple(key(d)): i for i, d in enumerate(serial)}
    for k in range(2):
        order = [position[tuple(key(d))] for d in got[k]]
        assert order == sorted(order), k
    assert fleet.report.as_dict() == serial[-1] and fleet.t_s == twin.t_s == 400.0


def test_ctrl_c_stops_the_burn_in():
    """The first step's burn-in ignored Ctrl-C (21 s for a large fleet). SIGINT while the
    burn-in runs now stops it within an hour of simulated time, as a run's: the fleet is
    left not burnt in, and the next burn_in() goes on and finishes it."""
    import os
    import signal
    import subprocess
    import sys

    # A helper thread sends SIGINT once the main thread is at the call into the C++ burn-in
    # (Fleet.burn_in's frame at its CALL), so that the signal cannot come before it starts:
    # Python would raise it there, without ever entering the burn-in.
    code = (
        "import dis, os, signal, sys, threading, packetgrid\n"
        "fleet = packetgrid.Fleet({'burn_in_h': 12.0, 'devices': [{'type': 'water_heater',\n"
        "                          'count': 20000}]}, threads=1)\n"
        "main, body = threading.main_thread().ident, packetgrid.Fleet.burn_in.__code__\n"
        "call = [i.offset for i in dis.get_instructions(body) if i.opname == 'CALL'][-1]\n"
        "def interrupt():\n"
        "    while True:\n"
        "        f = sys._current_frames()[main]\n"
        "        if f.f_code is body and f.f_lasti == call:\n"
        "            break\n"
        "    os.kill(os.getpid(), signal.SIGINT)\n"
        "threading.Thread(target=interrupt, daemon=True).start()\n"
        "try:\n"
        "    fleet.burn_in()\n"
        "    print('finished', fleet.burnt_in, flush=True)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', fleet.burnt_in, flush=True)\n"
        "fleet.burn_in()\n"
        "print('resumed', fleet.burnt_in, fleet.step(0.0).p_ref_mw, flush=True)\n"
    )
    # A deadline for a hang only: the burn-in takes seconds whether stopped or not.
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=600, env=dict(os.environ))
    assert p.returncode == 0, p.stderr
    assert p.stdout.split("\n")[:2] == ["interrupted False", "resumed True 0.0"], p.stdout
