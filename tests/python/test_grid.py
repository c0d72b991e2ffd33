"""pf and opf against MATPOWER's results (the shared reference cases)."""

import csv

import numpy as np
import pytest

import packetgrid
from conftest import shared_cases

CASES = shared_cases()
needs_cases = pytest.mark.skipif(CASES is None, reason="shared test cases not found")


def reference(name):
    with open(CASES / "reference" / name, newline="") as f:
        return np.array([[float(x) for x in row] for row in csv.reader(f) if row])


@needs_cases
def test_ac_power_flow_matches_matpower():
    r = packetgrid.pf(CASES / "matpower" / "case14.m", ac=True)
    ref = reference("case14_acpf_bus.csv")  # bus, Vm, Va as MATPOWER's runpf writes them
    assert np.array_equal(r["bus"]["bus"], ref[:, 0].astype(np.int64))
    # MATPOWER's file has 6 decimals; both solutions converge to 1e-8 pu.
    assert np.max(np.abs(r["bus"]["vm_pu"] - ref[:, 1])) < 1e-5
    assert np.max(np.abs(r["bus"]["va_deg"] - ref[:, 2])) < 1e-4
    assert r["iterations"] >= 2 and r["max_mismatch_pu"] < 1e-8


@needs_cases
def test_dc_power_flow_matches_matpower():
    r = packetgrid.pf(CASES / "matpower" / "case39.m")
    ref = reference("case39_dcpf_branch.csv")  # f_bus, t_bus, Pf
    assert np.max(np.abs(r["branch"]["pf_mw"] - ref[:, 2])) < 1e-4
    assert np.all(r["bus"]["vm_pu"] == 1.0)


@needs_cases
def test_dc_opf_matches_matpower():
    r = packetgrid.opf(CASES / "matpower" / "t_case9_opf.m")
    f = float((CASES / "reference" / "t_case9_opf_soln_dcopf_f.txt").read_text())
    gen = reference("t_case9_opf_soln_dcopf_gen.csv")
    # Interior-point tolerances (1e-8 relative) on either side; MATPOWER's file rounds to 6.
    assert r["objective"] == pytest.approx(f, rel=1e-6)
    assert np.max(np.abs(r["gen"]["pg_mw"] - gen[:, 1])) < 1e-3


def test_bad_cases_raise(tmp_path):
    with pytest.raises(packetgrid.IoError):
        packetgrid.pf(tmp_path / "missing.m")
    bad = tmp_path / "bad.m"
    bad.write_text("function mpc = bad\nmpc.baseMVA = 100;\nmpc.bus = [1 3 0 0;\n")
    with pytest.raises(packetgrid.ScenarioError, match="bad.m"):
        packetgrid.pf(bad)
