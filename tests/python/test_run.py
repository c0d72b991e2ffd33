"""run() against the CLI: the same numbers bit for bit, the same files byte for byte."""

import filecmp
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

import packetgrid
from conftest import SOURCE_DIR, read_csv_columns, run_cli, without_wall_clock


@pytest.fixture(scope="module")
def paper_agc(tmp_path_factory):
    """paper-agc (75 min, the paper's first experiment) by the CLI and by run()."""
    out = tmp_path_factory.mktemp("cli")
    run_cli("run", SOURCE_DIR / "scenarios" / "paper-agc.toml", "--out", out, "--quiet")
    result = packetgrid.run(SOURCE_DIR / "scenarios" / "paper-agc.toml", threads=2)
    return out, result


def test_timeseries_equals_the_clis_csv_bit_for_bit(paper_agc):
    out, result = paper_agc
    cli = read_csv_columns(out / "timeseries.csv")
    assert list(result.timeseries) == list(cli)
    for name, values in cli.items():
        array = result.timeseries[name]
        expected = np.array(values, dtype=array.dtype)
        # Exact: both are the nearest double (or the integer) to the same text.
        assert np.array_equal(array, expected), name
    assert result.timeseries["vpp_battery_requests"].dtype == np.int64
    assert result.timeseries["t_s"].dtype == np.float64


def test_summary_equals_the_clis_but_the_wall_clock(paper_agc):
    out, result = paper_agc
    import json

    cli = json.loads((out / "summary.json").read_text())
    assert without_wall_clock(result.summary) == without_wall_clock(cli)
    assert result.summary["wall_s"] > 0
    # The paper's first experiment: the battery saturates under AGC at about 36 minutes.
    first = result.summary["vpp"]["battery"]["first_saturation_s"] / 60
    assert 33 <= first <= 39
    assert result.events == cli["events"] and result.events[0]["kind"] == "load_step"


def test_write_gives_the_clis_files(paper_agc, tmp_path):
    out, result = paper_agc
    result.write(tmp_path / "py")
    cli_files = sorted(p.name for p in out.iterdir())
    assert sorted(p.name for p in (tmp_path / "py").iterdir()) == cli_files
    assert "paper_panels.png" in cli_files
    # Byte for byte, the figures included (gnuplot draws the same numbers the same way);
    # summary.json differs by its wall-clock figures (the test above).
    for name in cli_files:
        if name != "summary.json":
            assert filecmp.cmp(out / name, tmp_path / "py" / name, shallow=False), name
    result.write(tmp_path / "bare", figures=False)
    assert sorted(p.name for p in (tmp_path / "bare").iterdir()) == [
        "scenario.resolved.toml", "summary.json", "timeseries.csv"]


def test_write_into_a_folder_that_cannot_be_made_raises_and_leaves_nothing(paper_agc, tmp_path):
    _, result = paper_agc
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(packetgrid.IoError, match="cannot create the output folder"):
        result.write(blocker / "out")
    assert blocker.read_text() == "not a folder"


def test_ctrl_c_stops_a_run_cleanly(tmp_path):
    """SIGINT during run(): KeyboardInterrupt once the engine stops, the interpreter intact."""
    code = (
        "import packetgrid, sys\n"
        f"sc = packetgrid.load_scenario({str(SOURCE_DIR / 'scenarios' / 'paper-agc.toml')!r})\n"
        "print('running', flush=True)\n"
        "try:\n"
        "    packetgrid.run(sc, threads=1, progress=True)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True)\n"
        "    sys.exit(3)\n"
    )
    env = dict(os.environ)
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=env)
    assert p.stdout.readline().strip() == "running"
    # Inside the engine: its first progress line, the burn-in's start (seconds of work
    # before the run's end), is out.
    for line in p.stderr:
        if "burn-in of vpp" in line:
            break
    p.send_signal(signal.SIGINT)
    # A deadline for a hang only: the waiting thread looks for the signal every 50 ms and
    # the engine stops at its next step.
    rest, _ = p.communicate(timeout=300)
    assert p.returncode == 3 and rest.strip() == "interrupted"


def test_a_stop_token_stops_a_run():
    token = packetgrid.StopToken()
    token.set()
    with pytest.raises(KeyboardInterrupt):
        packetgrid.run(SOURCE_DIR / "scenarios" / "paper-agc.toml", threads=1, stop=token)


def test_bad_arguments_raise_naming_them():
    with pytest.raises(TypeError, match="threads"):
        packetgrid.run(SOURCE_DIR / "scenarios" / "paper-agc.toml", threads="two")
    with pytest.raises(TypeError, match="scenario"):
        packetgrid.run(42)
    with pytest.raises(packetgrid.IoError, match="no such scenario file"):
        packetgrid.run(SOURCE_DIR / "scenarios" / "missing.toml")
