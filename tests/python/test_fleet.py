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
