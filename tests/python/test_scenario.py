"""load_scenario and the Scenario object: values by attribute and key, the CLI's refusals."""

import pytest

import packetgrid
from conftest import SOURCE_DIR, run_cli

PAPER_AGC = SOURCE_DIR / "scenarios" / "paper-agc.toml"
PAPER_MPC = SOURCE_DIR / "scenarios" / "paper-mpc.toml"


def cli_error(*sets, scenario=PAPER_AGC):
    """The CLI's message for `packetgrid run SCENARIO --set ...` (it exits 2, writes nothing)."""
    args = ["run", scenario, "--out", "/nonexistent/never-written", "--quiet"]
    for s in sets:
        args += ["--set", s]
    p = run_cli(*args, check=False)
    assert p.returncode == 2, p.stderr
    line = p.stderr.strip().splitlines()[-1]
    assert line.startswith("error: ")
    return line[len("error: "):]


def test_values_read_as_attributes_and_items():
    sc = packetgrid.load_scenario(PAPER_MPC)
    assert sc.name == "paper-mpc" and sc.duration_s == 4500.0
    assert sc.mpc.horizon_steps == 25 == sc["mpc.horizon_steps"]
    assert sc.vpp[0].capacity_mwh == 45.0 == sc["vpp[0].capacity_mwh"] == sc["vpp.0.capacity_mwh"]
    assert sc.vpp["pem"].coordinator.rule == "predictive"
    assert len(sc.vpp) == 2 and [v.name for v in sc.vpp] == ["battery", "pem"]
    assert sc.grid.model == "dc"  # a default, not written in the file
    assert sc.to_dict()["mpc"]["horizon_steps"] == 25
    assert "mpc.horizon_steps" in sc and "mpc.nonsense" not in sc
    with pytest.raises(AttributeError):
        sc.nonsense


def test_values_write_as_overrides():
    sc = packetgrid.load_scenario(PAPER_MPC, set={"duration_s": 600, "mpc.horizon_steps": 10})
    assert sc.duration_s == 600.0 and sc.mpc.horizon_steps == 10
    sc.vpp[0].capacity_mwh = 30.0
    sc["vpp[1].devices[0].count"] = 2000
    sc.mpc.horizon_steps = 12  # replaces the earlier override of the same key
    assert sc.vpp["battery"].capacity_mwh == 30.0 and sc.vpp[1].devices[0].count == 2000
    assert sc.overrides == ["duration_s=600", "vpp[0].capacity_mwh=30.0",
                            "vpp[1].devices[0].count=2000", "mpc.horizon_steps=12"]
    twin = sc.copy()
    twin.duration_s = 1200
    assert sc.duration_s == 600.0 and twin.duration_s == 1200.0
    assert "duration_s = 1200.0" in twin.resolved_toml()


@pytest.mark.parametrize(
    "key, value, text, named",
    [
        ("duration_s", -5, "duration_s=-5", "duration_s"),  # breaks a rule
        ("vpp[1].devices[0].count", 0, "vpp[1].devices[0].count=0", "count"),
        ("mpc.nonsense", 1, "mpc.nonsense=1", "nonsense"),  # an unknown key
        ("controller", "sometimes", 'controller="sometimes"', "controller"),  # not a name
    ],
)
def test_a_refusal_is_the_clis_message(key, value, text, named):
    with pytest.raises(packetgrid.ScenarioError) as e:
        packetgrid.load_scenario(PAPER_MPC, set={key: value})
    assert str(e.value) == cli_error(text, scenario=PAPER_MPC)
    assert e.value.key == named
    assert e.value.file == f"--set {text}"


def test_a_string_where_a_number_belongs_names_the_key():
    sc = packetgrid.load_scenario(PAPER_AGC)
    with pytest.raises(packetgrid.ScenarioError) as e:
        sc.duration_s = "long"
    assert str(e.value) == cli_error('duration_s="long"')
    assert e.value.key == "duration_s" and e.value.rule == "must be a finite number"
    assert sc.duration_s == 4500.0 and sc.overrides == []  # left as it was
    with pytest.raises(TypeError, match="seed"):
        sc.seed = object()


def test_a_rule_refusal_carries_its_facts():
    with pytest.raises(packetgrid.ScenarioError) as e:
        packetgrid.load_scenario(PAPER_AGC, set={"vpp[0].capacity_mwh": -1})
    err = e.value
    assert (err.path, err.key, err.value) == ("vpp[0]", "capacity_mwh", "-1")
    assert "capacity_mwh" in err.rule and err.line == 1
    assert isinstance(err, ValueError)


def test_a_refusal_in_the_file_names_file_line_and_column(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\nseed = 1\nduration_s = 0.0\n[[vpp]]\nkind = "fleet"\n')
    with pytest.raises(packetgrid.ScenarioError) as e:
        packetgrid.load_scenario(bad)
    assert (e.value.file, e.value.line, e.value.column) == (str(bad), 3, 14)
    assert str(e.value).startswith(f"{bad}:3:14: duration_s = 0 violates")
    bad.write_text("name = [unclosed\n")
    with pytest.raises(packetgrid.ScenarioError, match="malformed TOML") as e:
        packetgrid.load_scenario(bad)
    assert e.value.key is None


def test_a_missing_file_is_an_os_error():
    with pytest.raises(packetgrid.IoError, match="missing.toml: no such scenario file") as e:
        packetgrid.load_scenario(SOURCE_DIR / "scenarios" / "missing.toml")
    assert isinstance(e.value, OSError)


def test_a_reference_the_case_lacks_is_refused_when_the_run_starts():
    sc = packetgrid.load_scenario(PAPER_AGC, set={"event[0].area": "nowhere"})
    with pytest.raises(packetgrid.ScenarioError) as e:
        packetgrid.run(sc, threads=1)
    assert e.value.key == "area" and e.value.path == "event[0]"
    assert str(e.value) == cli_error('event[0].area="nowhere"')


def test_a_file_over_the_limit_or_not_a_regular_file_is_an_os_error(tmp_path):
    """The hostile probe's load_scenario("/dev/zero") read without end: a scenario is a
    regular file of at most 16 MiB, or IoError names it."""
    big = tmp_path / "big.toml"
    big.write_text(PAPER_AGC.read_text() + "# " + "x" * (16 << 20) + "\n")  # valid but big
    with pytest.raises(packetgrid.IoError, match="over its limit of 16 MiB"):
        packetgrid.load_scenario(big)
    # Reached only with the limit in place: without it /dev/zero is read until memory ends.
    with pytest.raises(packetgrid.IoError, match="/dev/zero: the scenario is not a regular file"):
        packetgrid.load_scenario("/dev/zero")
