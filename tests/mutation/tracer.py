"""pytest plugin for mutate.py: which lines of the target files each test runs, and how long it takes.

Loaded only by mutate.py's trace run (``-p tracer`` with this folder on PYTHONPATH and
MMGEN_TRACE_INCLUDE / MMGEN_TRACE_DATA / MMGEN_TRACE_MAP set).  Lines are recorded with
coverage.py, one coverage context per test, so a mutant can be run against only the tests that
execute its line.

A test also "runs" what it gets from a cache another test or fixture filled: the lines executed
while a module- or session-scoped fixture it uses was set up, and those executed while the
solver it takes from make_solver's dict (tests/conftest.py) or from mmgen.runtime.run.simulate's
_SOLVERS was generated (rendering a solver runs codegen/model.py, layout.py, the templates).
Both caches are swapped for dicts that record who filled each key and who read it.  Child
processes (the CLI run as a user runs it) record under the context of the test that started them
(trace_site/sitecustomize.py, which reads MMGEN_TRACE_CONTEXT).
"""
from __future__ import annotations

import json
import os
import sys
import time
from collections import defaultdict

import coverage
import pytest

_ACTIVE = None


class RecordingDict(dict):
    """A cache dict that remembers which context filled each key, which contexts read it, and how long filling took."""

    def __init__(self, recorder, contents=()):
        super().__init__(contents)
        self.recorder = recorder
        self.missed_at = {}

    def _read(self, key):
        builder = self.recorder.builders.get((id(self), key))
        if builder is not None and builder != self.recorder.context:
            self.recorder.uses[self.recorder.context].add(builder)

    def __contains__(self, key):
        found = super().__contains__(key)
        if found:
            self._read(key)
        else:
            self.missed_at[key] = time.perf_counter()
        return found

    def __getitem__(self, key):
        self._read(key)
        return super().__getitem__(key)

    def get(self, key, default=None):
        self._read(key)
        return super().get(key, default)

    def __setitem__(self, key, value):
        self.recorder.builders[(id(self), key)] = self.recorder.context
        started = self.missed_at.pop(key, None)
        if started is not None:
            self.recorder.build_seconds[self.recorder.context] += time.perf_counter() - started
        super().__setitem__(key, value)


class Recorder:
    def __init__(self, include, data_file, map_file):
        self.cov = coverage.Coverage(data_file=data_file, data_suffix=True, include=include, config_file=False)
        self.map_file = map_file
        self.stack = [""]
        self.builders = {}                      # (id(cache), key) -> context that filled it
        self.uses = defaultdict(set)            # context -> contexts whose cached solvers it read
        self.build_seconds = defaultdict(float)
        self.fixture_context = {}               # id(fixturedef) -> its current context
        self.fixture_seconds = {}
        self.tests = {}
        self.counter = 0

    @property
    def context(self):
        return self.stack[-1]

    def push(self, name):
        self.stack.append(name)
        self._switch()

    def pop(self):
        self.stack.pop()
        self._switch()

    def _switch(self):
        self.cov.switch_context(self.context)
        os.environ["MMGEN_TRACE_CONTEXT"] = self.context
        simulate = sys.modules.get("mmgen.runtime.run.simulate")
        if simulate is not None and not isinstance(simulate._SOLVERS, RecordingDict):
            simulate._SOLVERS = RecordingDict(self, simulate._SOLVERS)

    # ---------------------------------------------------------------- hooks

    @pytest.hookimpl(hookwrapper=True)
    def pytest_fixture_setup(self, fixturedef, request):
        shared = fixturedef.scope != "function"
        if shared:
            self.counter += 1
            # the tag tells the trace's processes (one per test file) apart
            name = f"fixture|{os.environ.get('MMGEN_TRACE_TAG', '')}|{fixturedef.baseid}|{fixturedef.argname}|" \
                   f"{self.counter}"
            self.fixture_context[id(fixturedef)] = name
            self.push(name)
            started = time.perf_counter()
        outcome = yield
        if shared:
            self.fixture_seconds[name] = time.perf_counter() - started
            self.pop()
        if fixturedef.argname == "make_solver":
            value = outcome.get_result()
            for cell in getattr(value, "__closure__", None) or ():
                if type(cell.cell_contents) is dict:
                    cell.cell_contents = RecordingDict(self, cell.cell_contents)

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_protocol(self, item, nextitem):
        self.tests[item.nodeid] = {"seconds": 0.0, "outcome": "passed", "fixtures": []}
        self.push(item.nodeid)
        yield
        self.pop()

    @pytest.hookimpl(hookwrapper=True)
    def pytest_runtest_call(self, item):
        fixtures = []
        for argname in item.fixturenames:
            definitions = item._fixtureinfo.name2fixturedefs.get(argname)
            if definitions and id(definitions[-1]) in self.fixture_context:
                fixtures.append(self.fixture_context[id(definitions[-1])])
        self.tests[item.nodeid]["fixtures"] = fixtures
        yield

    def pytest_runtest_logreport(self, report):
        entry = self.tests.setdefault(report.nodeid, {"seconds": 0.0, "outcome": "passed", "fixtures": []})
        entry["seconds"] += report.duration
        if report.failed:
            entry["outcome"] = "failed"
        elif report.skipped and report.when != "teardown":
            entry["outcome"] = "skipped"

    def pytest_sessionfinish(self, session):
        self.cov.stop()
        self.cov.save()
        record = {"tests": self.tests, "uses": {k: sorted(v) for k, v in self.uses.items()},
                  "build_seconds": dict(self.build_seconds), "fixture_seconds": self.fixture_seconds}
        with open(self.map_file, "w") as handle:
            json.dump(record, handle, indent=1)


def pytest_configure(config):
    global _ACTIVE
    if _ACTIVE is not None or "MMGEN_TRACE_DATA" not in os.environ:
        return
    include = os.environ["MMGEN_TRACE_INCLUDE"].split(os.pathsep)
    _ACTIVE = Recorder(include, os.environ["MMGEN_TRACE_DATA"], os.environ["MMGEN_TRACE_MAP"])
    _ACTIVE.cov.start()
    _ACTIVE._switch()
    import mmgen.runtime.run.simulate  # noqa: F401  (so its solver cache is a recording one from the start)
    _ACTIVE._switch()
    config.pluginmanager.register(_ACTIVE, "mmgen-mutation-recorder")
