"""Runs in Python threads go in parallel: the GIL is released while the engine runs.

Checked by what another Python thread does meanwhile, never by wall times: how much two runs
in two threads gain over one depends on the machine and what else it runs, and is measured by
bench/python_bench.py --parallel.
"""

import threading

import packetgrid
from conftest import SOURCE_DIR

SCENARIO = SOURCE_DIR / "scenarios" / "paper-agc.toml"
SHORT = {"duration_s": 1800}
# Ten times the scenario's 75 minutes: the run the main thread stops lasts tens of seconds
# unstopped, far longer than a busy machine keeps a thread from running (a pass stops it
# seconds in, during the burn-in).
LONG = {"duration_s": 45000}


def test_another_thread_runs_python_while_the_engine_runs(capfd):
    """A run in a worker thread writes its progress on stderr; the main thread reads the
    first line (the burn-in starting, seconds before the run ends) as it comes and stops the
    run with its token. Were the GIL held for the run, the main thread could do neither
    before the run had ended, and the run would finish."""
    sc = packetgrid.load_scenario(SCENARIO, set=LONG)
    token = packetgrid.StopToken()
    outcome = []

    def go():
        try:
            packetgrid.run(sc, threads=1, progress=True, stop=token)
            outcome.append("finished")
        except KeyboardInterrupt:
            outcome.append("stopped")

    worker = threading.Thread(target=go)
    worker.start()
    seen = ""
    while "burn-in of vpp" not in seen and worker.is_alive():
        seen += capfd.readouterr().err
        worker.join(0.01)  # the poll's period
    token.set()
    worker.join()
    seen += capfd.readouterr().err
    assert "burn-in of vpp" in seen
    assert outcome == ["stopped"], seen


def test_two_runs_in_two_threads_give_what_one_gives():
    sc = packetgrid.load_scenario(SCENARIO, set=SHORT)
    one = packetgrid.run(sc, threads=1)
    results = [None, None]

    def go(i):
        results[i] = packetgrid.run(sc, threads=1)

    threads = [threading.Thread(target=go, args=(i,)) for i in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results[0].summary["vpp"] == results[1].summary["vpp"] == one.summary["vpp"]
    assert results[0].timeseries.keys() == one.timeseries.keys()
    for name, values in one.timeseries.items():
        assert (results[0].timeseries[name] == values).all(), name
        assert (results[1].timeseries[name] == values).all(), name
