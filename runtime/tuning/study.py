"""The search: CMA-ES (``cma``, N. Hansen's reference implementation) over the space's [0, 1] cube.

Study, sampler and storage are kept apart (as in optuna):

- the *journal* (:class:`Journal`) is the storage: one JSON line per
  evaluated candidate, appended with fsync as each result arrives, a torn
  last line (a crash mid-write) dropped on reading;
- the *sampler* is a ``cma.CMAEvolutionStrategy`` driven by ask/tell, one
  generation (population) per batch, its normal draws from a
  ``numpy.random.Generator`` seeded by the study's seed (``cma`` otherwise
  draws from numpy's global state);
- the *study* (:func:`search`) rebuilds the sampler from the journal by
  replaying it: the same seed asks the same candidates, whose costs are read
  back instead of recomputed, and a candidate that differs from its journal
  line is an error.  A resumed search is therefore the uninterrupted one,
  bit for bit, and the candidates, their costs and the order in which they
  are told do not depend on how many workers evaluated them.

Candidate 0 is *the given setting* (``settings.given_first``): the starting
point x0 is injected into the first population (``es.inject([x0],
force=True)`` before the first ask, so cma returns it as the first candidate
and ranks it with the others), and the evaluator is handed ``None`` for it,
meaning "the layouts' own values" (not x0's coordinates, which clip a
limit_floor of 0 to its lower bound).  A search therefore never ends worse
than the weights it started from.  The injection draws no random numbers
(the population's other candidates are cma's own first draws), and it is
replayed like any other candidate on resume.

When CMA-ES stops early (its step size or the costs' spread collapsed) it is
restarted from the best point so far with twice the population (IPOP),
seeded by (seed, restart), until the budget is spent.
"""
from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

JOURNAL_VERSION = 2          # 2: trial 0 is the given setting (a line says "given": true)
SIGMA0 = 0.25              # initial step size in the [0, 1] cube: a quarter of every family's range


class JournalError(ValueError):
    """A journal that does not belong to this study (one line, user facing)."""


@dataclass(frozen=True)
class Trial:
    number: int                 # evaluation order, 0 .. budget-1
    generation: int             # population counter over all restarts
    restart: int
    x: tuple                    # coordinates in [0, 1]
    cost: float
    record: dict = field(default_factory=dict)   # what the evaluation reports (status, settings, ...)
    given: bool = False         # the given setting (the layouts' own values), not the point x

    def as_json(self) -> str:
        return json.dumps({"kind": "trial", "number": self.number, "generation": self.generation,
                           "restart": self.restart, "x": list(self.x), "cost": self.cost,
                           "record": self.record, **({"given": True} if self.given else {})}, allow_nan=False)

    @property
    def point(self):
        """What the evaluator was handed: the coordinates, or None for the given setting."""
        return None if self.given else self.x


class Journal:
    """Append-only JSON lines; the first line identifies the study."""

    def __init__(self, path):
        self.path = Path(path)

    def read(self) -> tuple[dict | None, dict]:
        """(header, {number: Trial}); a torn or unparsable last line is dropped (and cut off the file)."""
        if not self.path.exists():
            return None, {}
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        complete, good_bytes, header, trials = [], 0, None, {}
        for k, line in enumerate(lines):
            last = k == len(lines) - 1
            if last and line == b"":
                break
            try:
                record = json.loads(line)
            except ValueError:
                if last or all(not rest.strip() for rest in lines[k + 1:]):
                    break           # a crash mid-append: drop it
                raise JournalError(f"{self.path}: line {k + 1} is not JSON; not a tuning journal") from None
            if last:                # complete JSON but no newline: treat as torn too
                break
            good_bytes += len(line) + 1
            complete.append(record)
        if good_bytes < len(data):
            with open(self.path, "r+b") as handle:
                handle.truncate(good_bytes)
                os.fsync(handle.fileno())
        for record in complete:
            if record.get("kind") == "header":
                header = record
            elif record.get("kind") == "trial":
                trials[int(record["number"])] = Trial(
                    number=int(record["number"]), generation=int(record["generation"]),
                    restart=int(record["restart"]), x=tuple(float(v) for v in record["x"]),
                    cost=float(record["cost"]), record=record.get("record", {}),
                    given=bool(record.get("given", False)))
        if complete and header is None:
            raise JournalError(f"{self.path}: no header line; not a tuning journal")
        return header, trials

    def _append(self, lines: list[str]):
        with open(self.path, "ab") as handle:
            handle.write("".join(line + "\n" for line in lines).encode())
            handle.flush()
            os.fsync(handle.fileno())

    def start(self, identity: dict):
        self._append([json.dumps({"kind": "header", "version": JOURNAL_VERSION, **identity})])

    def append(self, trial: Trial):
        self._append([trial.as_json()])


@dataclass(frozen=True)
class StudySettings:
    seed: int
    dimension: int
    x0: tuple
    popsize: int | None = None      # None: cma's default 4 + 3 ln(dimension)
    sigma0: float = SIGMA0
    given_first: bool = True        # candidate 0 is the given setting (module docstring)
    elitist: bool = False           # cma's CMA_elitist: the best so far joins every mean update

    def population(self, restart: int) -> int:
        base = self.popsize or 4 + int(3 * math.log(self.dimension))
        return base * 2 ** restart

    def identity(self) -> dict:
        return {"seed": self.seed, "dimension": self.dimension, "x0": list(self.x0),
                "popsize": self.popsize, "sigma0": self.sigma0, "given_first": self.given_first,
                "elitist": self.elitist}


def _strategy(settings: StudySettings, restart: int, x0):
    import cma

    rng = np.random.default_rng([settings.seed, restart])
    options = {"seed": np.nan,                          # leave numpy's global state alone
               "randn": lambda *size: rng.standard_normal(size),
               "bounds": [0.0, 1.0], "popsize": settings.population(restart),
               "verbose": -9, "verb_log": 0, "verb_disp": 0,
               "tolflatfitness": 3, "tolfun": 1e-9, "tolx": 1e-6, "CMA_elitist": bool(settings.elitist)}
    if settings.dimension == 1:
        # cma needs two coordinates; the second is a dummy that costs nothing
        x0 = list(x0) + [0.5]
    es = cma.CMAEvolutionStrategy(list(x0), settings.sigma0, options)
    if settings.given_first and restart == 0:
        es.inject([list(x0)], force=True)       # the first candidate asked (module docstring)
    return es


def search(settings: StudySettings, evaluate, budget: int, journal: Journal | None = None,
           identity: dict | None = None, on_trial=None, stop_below: float | None = None) -> list[Trial]:
    """Run (or resume) the search until ``budget`` candidates are evaluated; returns every trial.

    ``evaluate(xs, report, numbers)``: evaluates the coordinate vectors ``xs``
    (trial numbers ``numbers``; None: the given setting, candidate 0 with
    ``settings.given_first``; in any order, in parallel or not) and calls
    ``report(k, cost, record)`` for candidate k as soon as it is known.  ``on_trial(trial)`` is called for
    every trial, replayed ones included.  KeyboardInterrupt from ``evaluate``
    propagates after every reported trial is in the journal.  ``stop_below``:
    stop after the first round in which some trial cost less (whole rounds,
    so where it stops does not depend on the order results arrive in).
    """
    identity = {**(identity or {}), **settings.identity()}
    known: dict = {}
    if journal is not None:
        header, known = journal.read()
        if header is None:
            journal.start(identity)
        else:
            saved = {k: v for k, v in header.items() if k not in ("kind", "version")}
            if header.get("version") != JOURNAL_VERSION or saved != json.loads(json.dumps(identity)):
                changed = sorted(k for k in set(saved) | set(identity) if saved.get(k) != json.loads(
                    json.dumps(identity)).get(k))
                raise JournalError(f"{journal.path} belongs to another search (differs in: "
                                   f"{', '.join(changed) or 'version'}); remove it or use another --report")
    trials: list[Trial] = []
    number, generation, restart = 0, 0, 0
    x0 = list(settings.x0)
    dummy = settings.dimension == 1
    while number < budget:
        es = _strategy(settings, restart, x0)
        while number < budget and not es.stop():
            asked = es.ask()
            xs = [tuple(float(v) for v in (x[:1] if dummy else x)) for x in asked]
            given = [settings.given_first and number + k == 0 for k in range(len(xs))]
            take = min(len(xs), budget - number)
            costs: list = [None] * len(xs)
            todo = []
            for k in range(take):
                trial = known.get(number + k)
                if trial is None:
                    todo.append(k)
                    continue
                if trial.x != xs[k] or trial.generation != generation or trial.given != given[k]:
                    raise JournalError(f"{journal.path}: trial {number + k} was a different candidate "
                                       f"(another version of cma or numpy?); cannot resume")
                costs[k] = trial.cost
                trials.append(trial)
                if on_trial:
                    on_trial(trial)

            def report(j, cost, record, _todo=todo, _number=number, _generation=generation,
                       _restart=restart, _xs=xs, _costs=costs, _given=given):
                k = _todo[j]
                trial = Trial(_number + k, _generation, _restart, _xs[k], float(cost), record, _given[k])
                _costs[k] = trial.cost
                if journal is not None:
                    journal.append(trial)
                trials.append(trial)
                if on_trial:
                    on_trial(trial)

            if todo:
                evaluate([None if given[k] else xs[k] for k in todo], report, [number + k for k in todo])
                missing = [k for k in todo if costs[k] is None]
                if missing:
                    raise RuntimeError(f"the evaluator returned no cost for {len(missing)} candidate(s)")
            number += take
            generation += 1
            if take == len(xs):
                es.tell(asked, [float(c) for c in costs])
            if stop_below is not None and min(c for c in costs[:take]) < stop_below:
                budget = number
        if number >= budget:
            break
        x0 = list(best_trial(trials).x)
        restart += 1
    trials.sort(key=lambda t: t.number)
    return trials


def best_trial(trials) -> Trial | None:
    """Lowest cost, earliest on ties (so the answer does not depend on completion order)."""
    return min(trials, key=lambda t: (t.cost, t.number)) if trials else None
