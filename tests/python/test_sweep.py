"""sweep(): the cartesian product, each row what a run of its own gives."""

import pytest

import packetgrid
from conftest import SOURCE_DIR, without_wall_clock

# paper-mpc shortened: 8 minutes after a 1 h burn-in of a smaller fleet (the MPC solves 8
# times), so that four runs and their four twins take seconds.
SHORT = {"duration_s": 480, "vpp[1].burn_in_h": 1.0, "vpp[1].devices[0].count": 2000,
         "vpp[1].devices[1].count": 100, "vpp[1].offer_mw": 1.0}


@pytest.fixture(scope="module")
def base():
    return packetgrid.load_scenario(SOURCE_DIR / "scenarios" / "paper-mpc.toml", set=SHORT)


def test_a_2x2_sweep_equals_four_runs(base):
    values = {"mpc.horizon_steps": [10, 25], "vpp[0].capacity_mwh": [30.0, 45.0]}
    rows = packetgrid.sweep(base, values, workers=2)
    combos = [(10, 30.0), (10, 45.0), (25, 30.0), (25, 45.0)]
    assert [(r["mpc.horizon_steps"], r["vpp[0].capacity_mwh"]) for r in rows] == combos
    for row, (h, e) in zip(rows, combos):
        one = packetgrid.run(
            base.copy().set({"mpc.horizon_steps": h, "vpp[0].capacity_mwh": e}), threads=1)
        flat = {}
        packetgrid._flatten("", without_wall_clock(one.summary), flat)
        swept = {k: v for k, v in without_wall_clock(row).items() if k in flat}
        assert swept == flat  # every summary figure bit for bit, whatever the threads
        assert row["vpp.battery.energy_mwh"] == e
    # The runs differ where they should: a larger battery ends at a lower SoC.
    assert rows[0]["vpp.battery.soc_end"] > rows[1]["vpp.battery.soc_end"]


def test_a_bad_value_is_refused_before_any_run(base):
    with pytest.raises(packetgrid.ScenarioError, match="horizon_steps"):
        packetgrid.sweep(base, {"mpc.horizon_steps": [10, -1]})
    with pytest.raises(TypeError, match="a list of values"):
        packetgrid.sweep(base, {"mpc.horizon_steps": 10})
    with pytest.raises(TypeError, match="workers"):
        packetgrid.sweep(base, {"mpc.horizon_steps": [10]}, workers=0)


def test_runs_that_start_together_in_a_fresh_interpreter_finish():
    """Two runs in two threads as the first NumPy arrays the module makes: a first use of
    NumPy's C API from two threads at once once deadlocked (it is set up at import now)."""
    import subprocess
    import sys

    code = (
        "import packetgrid\n"
        f"sc = packetgrid.load_scenario({str(SOURCE_DIR / 'scenarios' / 'fleet-tracking.toml')!r},\n"
        "    set={'duration_s': 20, 'vpp[0].burn_in_h': 0.0, 'vpp[0].devices[0].count': 100,\n"
        "         'vpp[0].devices[1].count': 10})\n"
        "rows = packetgrid.sweep(sc, {'seed': [1, 2, 3, 4]}, workers=4, threads=1)\n"
        "print(len(rows))\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "4"


def test_a_product_over_the_limit_is_refused_before_anything_is_built(base):
    """The hostile probe's sweep of 10^12 runs built the whole product in memory. A product
    over MAX_SWEEP_RUNS, or one key with more values (an endless iterator among them), is
    refused before any combination is made or loaded."""
    import itertools

    # 101 x 100 = 10,100 runs: the first combination's horizon of -1 would be refused by the
    # loader if the product were built; the limit speaks first.
    over = {"mpc.horizon_steps": [-1] + list(range(1, 101)), "seed": range(100)}
    with pytest.raises(ValueError, match=r"product is 10,100 runs, over the limit of 10,000"):
        packetgrid.sweep(base, over)
    # A failed check ends the test there: without the limit, the next two would fill memory.
    with pytest.raises(ValueError, match=r"product is 100,000,000 runs"):
        packetgrid.sweep(base, {"seed": range(10_000), "mpc.horizon_steps": range(1, 10_001)})
    with pytest.raises(ValueError, match=r"seed: more than 10,000 values"):
        packetgrid.sweep(base, {"seed": itertools.count()})
    assert packetgrid.MAX_SWEEP_RUNS == 10_000
