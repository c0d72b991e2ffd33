"""packetgrid from Python: scenarios, runs, sweeps, power flows and a steppable PEM fleet.

The C++ engine does the work (the extension ``packetgrid._core``) with the GIL released, so
runs in Python threads proceed in parallel. A scenario is loaded, checked and refused exactly
as ``packetgrid run`` loads it; a run gives the CLI's numbers bit for bit. docs/python.md is
the guide; every function here has its own docstring.

    >>> import packetgrid
    >>> sc = packetgrid.load_scenario("scenarios/paper-agc.toml", set={"duration_s": 600})
    >>> sc.mpc.horizon_s = 1800          # or sc["mpc.horizon_s"] = 1800
    >>> result = packetgrid.run(sc, threads=2)
    >>> result.timeseries["vpp_battery_soc"]    # a NumPy array, one per column
    >>> result.summary["vpp"]["battery"]["first_saturation_s"]
    >>> result.write("out/paper-agc")           # the CLI's files

Units are in the names (MW, MWh, s, Hz, pu); VPP powers are consumption-positive regulation
power, as in the CLI's outputs.
"""

from __future__ import annotations

import concurrent.futures
import itertools
import json
import math
import numbers
import os
import re
import tomllib

import numpy as _np

from . import _core
from ._core import IoError, Report, ScenarioError, SolverError

__version__ = _core.__version__
__all__ = [
    "Fleet",
    "IoError",
    "MAX_SWEEP_RUNS",
    "Report",
    "Result",
    "Scenario",
    "ScenarioError",
    "SolverError",
    "StopToken",
    "load_scenario",
    "opf",
    "pf",
    "run",
    "sweep",
]

StopToken = _core.StopToken


def _report_as_dict(report):
    """The Report's fields as a dict, in their order."""
    return {k: getattr(report, k) for k, v in vars(Report).items() if isinstance(v, property)}


Report.as_dict = _report_as_dict


def _toml_literal(value, key):
    """A Python value as the TOML text of a ``--set key=value`` override."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Integral):
        return str(int(value))
    if isinstance(value, numbers.Real):
        x = float(value)
        if math.isnan(x):
            return "nan"
        if math.isinf(x):
            return "inf" if x > 0 else "-inf"
        return repr(x)  # the shortest text that reads back to the same double
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # JSON's escapes are TOML's
    if hasattr(value, "tolist") and not isinstance(value, numbers.Number):
        value = value.tolist()  # a NumPy array
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_literal(v, key) for v in value) + "]"
    if isinstance(value, dict):
        items = (f"{json.dumps(str(k))} = {_toml_literal(v, key)}" for k, v in value.items())
        return "{" + ", ".join(items) + "}"
    raise TypeError(
        f"{key}: a value of type {type(value).__name__} has no scenario value "
        "(give a number, a string, a bool, a list or a dict)"
    )


_PATH_PART = re.compile(r"[^.\[\]]+")


def _key_parts(key):
    """'vpp[0].devices.1.count' -> ['vpp', 0, 'devices', 1, 'count'], as --set reads keys."""
    if not isinstance(key, str) or not key:
        raise TypeError(f"a scenario key is a non-empty string, got {key!r}")
    return [int(p) if p.isdigit() else p for p in _PATH_PART.findall(key)]


def _join(prefix, name):
    if isinstance(name, int):
        return f"{prefix}[{name}]"
    return f"{prefix}.{name}" if prefix else name


class Scenario:
    """A scenario as the CLI loads it: a file and the overrides applied to it.

    Every value the run uses (the file's, the defaults, the overrides) reads as an attribute
    or as an item by its dotted key: ``sc.duration_s``, ``sc.mpc.horizon_s``,
    ``sc.vpp[0].devices[1].count``, ``sc["vpp[0].pem.packet_s"]``; a table reads as a view
    (``.to_dict()`` for a plain dict), an array of tables as a sequence of views (a VPP also
    by its name: ``sc.vpp["battery"]``). Setting a value is a ``--set key=value`` override:
    the scenario is read again at once and a key or a value the CLI would refuse raises
    ScenarioError with the CLI's message, leaving the scenario as it was.
    """

    __slots__ = ("_path", "_overrides", "_core", "_values")

    def __init__(self, path, overrides=()):
        """Loads ``path`` with ``overrides`` ('key=value' strings, as ``--set`` takes)."""
        object.__setattr__(self, "_path", os.fspath(path))
        self._reload(list(overrides))

    def _reload(self, overrides):
        core = _core.load_scenario(self._path, overrides)
        object.__setattr__(self, "_core", core)
        object.__setattr__(self, "_overrides", overrides)
        object.__setattr__(self, "_values", tomllib.loads(core.resolved_toml))

    @property
    def path(self):
        """The scenario file."""
        return self._path

    @property
    def overrides(self):
        """The 'key=value' overrides applied to the file, in order."""
        return list(self._overrides)

    def copy(self):
        """An independent scenario with the same file and overrides."""
        twin = object.__new__(Scenario)
        for slot in Scenario.__slots__:
            object.__setattr__(twin, slot, getattr(self, slot))
        object.__setattr__(twin, "_overrides", list(self._overrides))
        return twin

    def set(self, values):
        """Sets several keys at once from a dict (each as ``sc[key] = value``)."""
        for key, value in values.items():
            self[key] = value
        return self

    def resolved_toml(self):
        """Every value the run uses, as TOML (the run's scenario.resolved.toml)."""
        return self._core.resolved_toml

    def to_dict(self):
        """Every value the run uses, as nested dicts and lists."""
        return json.loads(json.dumps(self._values))

    def keys(self):
        return self._values.keys()

    def __contains__(self, key):
        try:
            self[key]
        except KeyError:
            return False
        return True

    def __getitem__(self, key):
        node = self._values
        for part in _key_parts(key):
            try:
                node = node[part]
            except (KeyError, IndexError, TypeError):
                raise KeyError(f"{key}: not a key of scenario '{self._core.name}'") from None
        return _view(self, key, node)

    def __setitem__(self, key, value):
        assignment = f"{key}={_toml_literal(value, key)}"
        kept = [o for o in self._overrides if o.split("=", 1)[0] != key]
        self._reload(kept + [assignment])

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self[name]
        except KeyError:
            raise AttributeError(f"scenario '{self._core.name}' has no key '{name}'") from None

    def __setattr__(self, name, value):
        self[name] = value

    def __dir__(self):
        return list(super().__dir__()) + list(self._values)

    def __repr__(self):
        return f"<packetgrid.Scenario '{self._core.name}' from {self._path}, {len(self._overrides)} overrides>"


class _Table:
    """A table of a scenario, read and written through it by key."""

    __slots__ = ("_root", "_key")

    def __init__(self, root, key):
        object.__setattr__(self, "_root", root)
        object.__setattr__(self, "_key", key)

    def __getitem__(self, name):
        return self._root[_join(self._key, name)]

    def __setitem__(self, name, value):
        self._root[_join(self._key, name)] = value

    def __getattr__(self, name):
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self[name]
        except KeyError:
            raise AttributeError(f"{self._key} has no key '{name}'") from None

    def __setattr__(self, name, value):
        self[name] = value

    def __contains__(self, name):
        return _join(self._key, name) in self._root

    def keys(self):
        return self.to_dict().keys()

    def to_dict(self):
        """The table's values as nested dicts and lists."""
        node = self._root.to_dict()
        for part in _key_parts(self._key):
            node = node[part]
        return node

    def __dir__(self):
        return list(super().__dir__()) + list(self.keys())

    def __repr__(self):
        return f"<{self._key}: {self.to_dict()!r}>"


class _TableList:
    """An array of tables of a scenario ([[vpp]], [[event]], ...)."""

    __slots__ = ("_root", "_key", "_size")

    def __init__(self, root, key, size):
        self._root, self._key, self._size = root, key, size

    def __len__(self):
        return self._size

    def __getitem__(self, index):
        if isinstance(index, str):  # an entry by its name
            for i in range(self._size):
                if self._root[_join(self._key, i)].to_dict().get("name") == index:
                    return self._root[_join(self._key, i)]
            raise KeyError(f"{self._key}: no entry named '{index}'")
        if index < 0:
            index += self._size
        if not 0 <= index < self._size:
            raise IndexError(f"{self._key}[{index}]: {self._size} entries")
        return self._root[_join(self._key, index)]

    def __iter__(self):
        return (self[i] for i in range(self._size))

    def __repr__(self):
        return f"<{self._key}: {self._size} tables>"


def _view(root, key, node):
    if isinstance(node, dict):
        return _Table(root, key)
    if isinstance(node, list) and node and all(isinstance(x, dict) for x in node):
        return _TableList(root, key, len(node))
    if isinstance(node, list):
        return json.loads(json.dumps(node))  # a copy: write through the scenario
    return node


def load_scenario(path, set=None):
    """Loads a scenario file as ``packetgrid run PATH --set k=v ...`` would.

    ``set`` is a dict of values by dotted key (``{"mpc.horizon_s": 1800,
    "vpp[0].devices[0].count": 2000}``). A malformed file, an unknown key, a wrong type or a
    value that breaks a rule raises ScenarioError with the CLI's message (file:line:col, key,
    rule); a missing file, one that is not a regular file or one over 16 MiB raises IoError
    (an OSError) naming it.
    """
    sc = Scenario(path)
    if set:
        sc.set(set)
    return sc


class Result:
    """A finished run: its timeseries, summary and event log, and its files.

    ``timeseries`` is a dict of NumPy arrays, one per column of timeseries.csv (count
    columns as int64, the rest float64), each value the file's own number; the arrays own
    the engine's buffers (no copy). ``summary`` is summary.json as a dict, ``events`` its
    event log. ``pandas.DataFrame(result.timeseries)`` is the timeseries as a frame.
    """

    def __init__(self, scenario, raw):
        self.scenario = scenario
        self.timeseries = dict(zip(raw["columns"], raw["arrays"]))
        self._files = raw["files"]
        self.summary = json.loads(self._files["summary.json"])
        self.events = self.summary.get("events", [])

    @property
    def files(self):
        """The run's files as bytes by name (timeseries.csv, summary.json, scenario.resolved.toml)."""
        return dict(self._files)

    def write(self, directory, figures=True):
        """Writes the CLI's files into ``directory`` (all or nothing), and its figures
        (PNG, through gnuplot) unless ``figures`` is False."""
        core = self.scenario._core if isinstance(self.scenario, Scenario) else self.scenario
        _core.write_outputs(core, self._files, os.fspath(directory), figures)

    def __repr__(self):
        rows = len(next(iter(self.timeseries.values()), []))
        return f"<packetgrid.Result '{self.summary.get('scenario')}': {rows} rows, {len(self.timeseries)} columns>"


def _scenario(scenario):
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, (str, os.PathLike)):
        return load_scenario(scenario)
    raise TypeError(f"scenario: a packetgrid.Scenario or a path, got {type(scenario).__name__}")


def _count(name, value, at_least):
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < at_least:
        raise TypeError(f"{name}: an integer >= {at_least}, got {value!r}")
    return int(value)


def run(scenario, threads=0, progress=False, stop=None):
    """Runs a scenario (a Scenario or a path) and returns its Result.

    ``threads`` are the engine's worker threads (0: one per core); results do not depend on
    it. ``progress`` prints the CLI's progress lines on stderr. The GIL is released while the
    engine runs. Ctrl-C stops the run at its next step and raises KeyboardInterrupt; so does
    ``stop.set()`` from another thread, with ``stop`` a packetgrid.StopToken. A scenario the
    engine refuses (a machine or bus the case does not have) raises ScenarioError.
    """
    sc = _scenario(scenario)
    threads = _count("threads", threads, 0)
    return Result(sc, _core.run(sc._core, threads, bool(progress), stop))


def _flatten(prefix, node, out):
    if isinstance(node, dict):
        for k, v in node.items():
            _flatten(f"{prefix}.{k}" if prefix else k, v, out)
    elif not isinstance(node, list):
        out[prefix] = node


# The most runs one sweep() makes. Every combination is loaded and checked before the first
# run starts, each a scenario in memory, so a product of 10^12 (the hostile probe's) would
# exhaust memory long before a run; 10,000 runs of seconds each are already hours.
MAX_SWEEP_RUNS = 10_000


def _sweep_choices(keys, values):
    """Each key's values as a list, none longer than MAX_SWEEP_RUNS (an endless iterator is
    refused, not read), and the product of their counts within it, before any is combined."""
    choices = []
    for k in keys:
        v = values[k]
        if isinstance(v, (str, bytes)) or not hasattr(v, "__iter__"):
            raise TypeError(f"{k}: a list of values to sweep, got {type(v).__name__}")
        choices.append(list(itertools.islice(v, MAX_SWEEP_RUNS + 1)))
        if len(choices[-1]) > MAX_SWEEP_RUNS:
            raise ValueError(f"{k}: more than {MAX_SWEEP_RUNS:,} values to sweep "
                             f"(packetgrid.MAX_SWEEP_RUNS)")
    runs = math.prod(len(c) for c in choices)
    if runs > MAX_SWEEP_RUNS:
        raise ValueError(f"values: their product is {runs:,} runs, over the limit of "
                         f"{MAX_SWEEP_RUNS:,} a sweep makes (packetgrid.MAX_SWEEP_RUNS)")
    return choices


def sweep(scenario, values, workers=1, threads=None, progress=False):
    """Runs the cartesian product of ``values`` ({key: [v1, v2, ...]}) over ``scenario``.

    Returns one row per run, in the product's order (the last key varying fastest): a dict
    of the swept keys' values and the run's summary flattened to dotted keys
    (``vpp.battery.first_saturation_s``, ``wall_s``; the event log left out), ready for
    ``pandas.DataFrame(rows)``. Every combination is loaded and checked before any runs, so
    a bad value raises ScenarioError at once. ``workers`` runs go at a time, in threads, each
    with ``threads`` engine threads (default: the cores shared among the workers). A product
    of more than MAX_SWEEP_RUNS (10,000) runs raises ValueError before anything is loaded.
    """
    base = _scenario(scenario)
    workers = _count("workers", workers, 1)
    if threads is None:
        threads = max(1, (os.cpu_count() or 1) // workers)
    threads = _count("threads", threads, 0)
    if not isinstance(values, dict) or not values:
        raise TypeError("values: a dict {key: [values, ...]} with at least one key")
    keys = list(values)
    combos = list(itertools.product(*_sweep_choices(keys, values)))
    scenarios = [base.copy().set(dict(zip(keys, combo))) for combo in combos]
    stop = StopToken()

    def one(sc):
        return run(sc, threads=threads, progress=progress, stop=stop)

    with concurrent.futures.ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(one, sc) for sc in scenarios]
        try:
            results = [f.result() for f in futures]
        except BaseException:
            stop.set()  # Ctrl-C or a failed run: the other runs stop at their next step
            for f in futures:
                f.cancel()
            raise
    rows = []
    for combo, result in zip(combos, results):
        row = dict(zip(keys, combo))
        _flatten("", result.summary, row)
        rows.append(row)
    return rows


def pf(case, ac=False):
    """Power flow of a MATPOWER (.m) or PSS/E (.raw) case, as ``packetgrid pf``.

    Returns {'case', 'bus': {'bus', 'vm_pu', 'va_deg'}, 'branch': {'f_bus', 't_bus',
    'pf_mw'}, 'gen': {'bus', 'pg_mw'}}, each table a dict of NumPy arrays in the case's row
    order; an AC solution adds 'iterations' and 'max_mismatch_pu'. A case that does not
    converge raises SolverError; a malformed one ScenarioError naming file and line.
    """
    return _core.pf(os.fspath(case), bool(ac))


def opf(case):
    """DC optimal power flow of a case with gencost, as ``packetgrid opf``.

    Returns {'case', 'objective' ($/h), 'iterations', 'gen': {'bus', 'pg_mw'}}.
    """
    return _core.opf(os.fspath(case))


def _fleet_scenario(spec, seed, device_step_s, start_hour):
    """A one-VPP scenario around a [[vpp]] table given as a dict."""
    table = {"name": "pem", "kind": "fleet"}
    table.update(spec)
    text = (
        f'name = "fleet"\nseed = {_toml_literal(seed, "seed")}\n'
        f'device_step_s = {_toml_literal(device_step_s, "device_step_s")}\n'
        f'start_hour = {_toml_literal(start_hour, "start_hour")}\n'
        f'vpp = [{_toml_literal(table, "vpp")}]\n'
    )
    return _core.parse_scenario(text, "Fleet spec")


class Fleet:
    """A PEM fleet behind its coordinator, stepped from Python: close your own loop.

    ``spec`` is a Scenario (or a scenario's path) and one of its fleet VPPs (``vpp``: its
    name or index; default the first fleet), or a dict with the keys of a ``[[vpp]]`` table
    (``{"devices": [{"type": "water_heater", "count": 10000}], "coordinator": {"rule":
    "predictive"}}``; docs/scenario.md). ``seed`` is the scenario's seed (default: the
    scenario's, or 1); the fleet is the one ``packetgrid run`` builds for that VPP, with the
    same random streams, so fed the references the run gave it, it reports what the run
    recorded. The burn-in runs on the first step (or call ``burn_in()``).

    ``step(p_ref_mw)`` runs one device step (``period_s``) under a regulation reference
    (consumption-positive MW) and returns its Report; ``reference(t_s)`` is the scenario's
    own reference signal for the VPP.
    """

    def __init__(self, spec, seed=None, vpp=None, threads=0, device_step_s=2.0, start_hour=6.0):
        if isinstance(spec, (str, os.PathLike)):
            spec = load_scenario(spec)
        if isinstance(spec, Scenario):
            sc = spec if seed is None else spec.copy().set({"seed": seed})
            index = self._index(sc, vpp)
            core = sc._core
        elif isinstance(spec, dict):
            if vpp is not None:
                raise TypeError("vpp: only with a scenario (a dict is one VPP)")
            core = _fleet_scenario(spec, 1 if seed is None else seed, device_step_s, start_hour)
            index = 0
        else:
            raise TypeError(f"spec: a Scenario, a path or a dict, got {type(spec).__name__}")
        self._core = _core.FleetCore(core, index, _count("threads", threads, 0))

    @staticmethod
    def _index(sc, vpp):
        vpps = sc.to_dict().get("vpp", [])
        fleets = [i for i, v in enumerate(vpps) if v.get("kind") == "fleet"]
        if vpp is None:
            if not fleets:
                raise ScenarioError(f"{sc.path}: the scenario has no fleet VPP")
            return fleets[0]
        for i, v in enumerate(vpps):
            if vpp == i or vpp == v.get("name"):
                if i not in fleets:
                    raise ScenarioError(f"{sc.path}: vpp '{v.get('name')}' is not a fleet")
                return i
        raise ScenarioError(f"{sc.path}: no VPP {vpp!r}")

    def burn_in(self):
        """Brings the fleet to its state at t = 0 (the scenario's burn_in_h). Ctrl-C stops
        it within an hour of simulated time (KeyboardInterrupt); the next call, or the next
        step, goes on from there."""
        self._core.burn_in()

    def step(self, p_ref_mw):
        """One device step under reference ``p_ref_mw`` (MW, finite, within +-1e5); returns
        its Report. Steps from several threads run one at a time."""
        if isinstance(p_ref_mw, (bool, _np.bool_)):  # the C++ side's cast takes them as 0, 1
            raise TypeError(f"p_ref_mw: a number of MW, got {type(p_ref_mw).__name__}")
        try:  # the C++ side converts and checks the number: little more on every step's path
            return self._core.step(p_ref_mw)
        except TypeError:
            raise TypeError(f"p_ref_mw: a number of MW, got {type(p_ref_mw).__name__}") from None

    def reference(self, t_s):
        """The scenario's reference for this VPP at ``t_s`` (its points and regulation signal)."""
        return self._core.reference_mw(float(t_s))

    def _forward(name, doc):
        return property(lambda self: getattr(self._core, name), doc=doc)

    report = _forward("report", "The last step's Report.")
    t_s = _forward("t_s", "Simulated time since t = 0 (the end of the last step).")
    period_s = _forward("period_s", "The device step, s.")
    devices = _forward("devices", "How many devices the fleet has.")
    burnt_in = _forward("burnt_in", "Whether the burn-in has run to its end.")
    seed = _forward("seed", "The fleet's own seed (the scenario's and the VPP's index, as the run has it).")
    del _forward

    def __repr__(self):
        return f"<packetgrid.Fleet: {self.devices} devices, t = {self.t_s} s>"
