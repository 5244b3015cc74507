"""The C integrator's dip search, function by function, against closed forms.

Inside an accepted step the integrator locates the minima of the EXTREMA
entries (clearances, peak speeds, ...): a cubic Hermite model of each entry
from its values and rates at both ends (hermite_minimum), a rule that decides
whether the model's interior minimum is worth an evaluation or a search
(plan_dip: the prefilter on the end rates, EXTREMA_GAIN, EXTREMA_DEPTH,
EXTREMA_SHALLOW, EXTREMA_BRACKET as <prefix>_integrator.h documents them) and
a Brent search along the interpolant (brent_minimum).  They are static; the
generated source exposes thin wrappers of them under MMGEN_INTEGRATOR_TESTING,
compiled here into a test library and called through ctypes.

The references are independent of the C (and of runtime/run/integration.py's
mirror of the rule): the cubic is built from the Hermite basis polynomials
with numpy, its stationary points are numpy's roots of its derivative, and
the functions searched have known minimisers.
"""
from __future__ import annotations

import ctypes
import re
import subprocess

import numpy as np
import pytest

import mmgen
from mmgen.build import find_compiler

SHAPE = (1, 2, 0, 0)
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", "-fPIC", "-shared"]
OBJECTIVE = ctypes.CFUNCTYPE(ctypes.c_double, ctypes.c_double, ctypes.c_void_p)
DIP_NONE, DIP_SHALLOW, DIP_SEARCH = 0, 1, 2


class Search:
    """The test library's entry points and the header's search constants."""

    def __init__(self, directory, prefix, library):
        header = (directory / f"{prefix}_integrator.h").read_text()
        P = prefix.upper()
        self.constants = {name: float(re.search(rf"#define {P}_{name} (\S+)", header).group(1))
                          for name in ("EXTREMA_DEPTH", "EXTREMA_GAIN", "EXTREMA_SHALLOW", "EXTREMA_BRACKET",
                                       "EXTREMA_TOLERANCE", "EXTREMA_EVALUATIONS")}
        lib = ctypes.CDLL(str(library))
        double_p = ctypes.POINTER(ctypes.c_double)
        self._hermite = lib[f"{prefix}_testing_hermite_minimum"]
        self._hermite.restype = ctypes.c_int
        self._hermite.argtypes = [ctypes.c_double] * 4 + [double_p] * 2
        self._plan = lib[f"{prefix}_testing_plan_dip"]
        self._plan.restype = ctypes.c_int
        self._plan.argtypes = [ctypes.c_double] * 6 + [double_p] * 4
        self._brent = lib[f"{prefix}_testing_brent_minimum"]
        self._brent.restype = ctypes.c_double
        self._brent.argtypes = [OBJECTIVE, ctypes.c_void_p] + [ctypes.c_double] * 3

    def hermite(self, f0, d0, f1, d1):
        """(found, theta, value)."""
        theta, value = ctypes.c_double(np.nan), ctypes.c_double(np.nan)
        found = self._hermite(f0, d0, f1, d1, ctypes.byref(theta), ctypes.byref(value))
        return bool(found), theta.value, value.value

    def plan(self, f0, r0, f1, r1, h, running):
        """(plan, theta, bottom, lo, hi)."""
        out = [ctypes.c_double(np.nan) for _ in range(4)]
        plan = self._plan(f0, r0, f1, r1, h, running, *map(ctypes.byref, out))
        return (plan, *(v.value for v in out))

    def brent(self, function, a, b, guess):
        """(theta found, every theta evaluated in order)."""
        calls = []

        def objective(theta, _context):
            calls.append(theta)
            return function(theta)

        callback = OBJECTIVE(objective)        # kept alive for the call
        return self._brent(callback, None, a, b, guess), calls


@pytest.fixture(scope="module")
def search(tmp_path_factory):
    folder = tmp_path_factory.mktemp("search")
    report = mmgen.generate(*SHAPE, output=folder, compile=False)
    prefix, directory = report.config.prefix, report.directory
    library = folder / f"lib{prefix}_testing.so"
    # warning-free under the strict flags with the test block compiled in, as without it
    proc = subprocess.run([*find_compiler().split(), *STRICT, "-DMMGEN_INTEGRATOR_TESTING", f"-I{directory}",
                           "-o", str(library), str(directory / f"{prefix}.c"),
                           str(directory / f"{prefix}_integrator.c"), "-lm"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return Search(directory, prefix, library)


def test_a_normal_build_has_no_test_entry_points(tmp_path):
    report = mmgen.generate(*SHAPE, output=tmp_path, compile=False)
    prefix = report.config.prefix
    obj = tmp_path / "integrator.o"
    subprocess.run([*find_compiler().split(), *STRICT[:-1], "-c", "-o", str(obj),
                    str(report.directory / f"{prefix}_integrator.c")], check=True)
    symbols = subprocess.run(["nm", str(obj)], capture_output=True, text=True, check=True).stdout
    assert f"{prefix}_integrate" in symbols and "_testing_" not in symbols


# ------------------------------------------------------------------ the cubic Hermite model

def cubic(f0, d0, f1, d1) -> np.polynomial.Polynomial:
    """The cubic Hermite interpolant on [0, 1] from its basis polynomials."""
    P = np.polynomial.Polynomial
    h00, h10, h01, h11 = P([1, 0, -3, 2]), P([0, 1, -2, 1]), P([0, 0, 3, -2]), P([0, 0, -1, 1])
    return f0 * h00 + d0 * h10 + f1 * h01 + d1 * h11


def ends_of(p: np.polynomial.Polynomial):
    """(f0, d0, f1, d1) of a polynomial of degree <= 3 on [0, 1]."""
    dp = p.deriv()
    return p(0.0), dp(0.0), p(1.0), dp(1.0)


def reference_minimum(f0, d0, f1, d1):
    """(found, theta, value): the lowest local minimum of the interpolant strictly inside (0, 1)."""
    p = cubic(f0, d0, f1, d1)
    dp = p.deriv()
    # a leading coefficient that is round-off (a quadratic) would give numpy a spurious huge root
    dp = dp.trim(1e-13 * np.abs(dp.coef).max())
    best = None
    for root in dp.roots():
        if abs(root.imag) > 1e-12 * max(1.0, abs(root.real)):
            continue
        s = root.real
        if 0.0 < s < 1.0 and p.deriv(2)(s) > 0 and (best is None or p(s) < best[1]):
            best = (s, p(s))
    return (False, np.nan, np.nan) if best is None else (True, *best)


def test_hermite_minimum_is_the_cubics_lowest_interior_local_minimum(search):
    rng = np.random.default_rng(12)
    found = 0
    for f0, d0, f1, d1 in rng.normal(0.0, 2.0, size=(400, 4)):
        expected = reference_minimum(f0, d0, f1, d1)
        got = search.hermite(f0, d0, f1, d1)
        assert got[0] == expected[0], (f0, d0, f1, d1, got, expected)
        if expected[0]:
            found += 1
            assert got[1] == pytest.approx(expected[1], abs=1e-9)
            assert got[2] == pytest.approx(expected[2], abs=1e-9 * (1 + abs(expected[2])))
    assert 50 < found < 350           # both outcomes are exercised


def test_a_stationary_point_beyond_the_step_is_not_a_dip(search):
    # p' = 3 (s + 1)(s - 1.5): falling all over [0, 1], its local minimum at s = 1.5 lies outside the step
    p = np.polynomial.Polynomial([5.0, -4.5, -0.75, 1.0])
    assert sorted(p.deriv().roots()) == pytest.approx([-1.0, 1.5])
    assert not reference_minimum(*ends_of(p))[0]
    assert not search.hermite(*ends_of(p))[0]
    # the same cubic shifted so that its minimum is at s = 0.5 inside the step is found
    q = p(np.polynomial.Polynomial([1.0, 1.0]))        # q(s) = p(s + 1): minimum at s = 0.5
    found, theta, value = search.hermite(*ends_of(q))
    assert found and theta == pytest.approx(0.5) and value == pytest.approx(p(1.5))


@pytest.mark.parametrize("p, theta", [
    # positive at both ends, a dip in between: a quadratic (the model's degenerate case a = 0) ...
    (np.polynomial.Polynomial([1.0, -3.0, 3.0]), 0.5),
    # ... and a cubic falling at both ends, with its minimum at 0.2 and its maximum at 0.95
    (np.polynomial.Polynomial([1.0, -0.57, 1.725, -1.0]), 0.2),
    # a minimum close to either end of the step
    (np.polynomial.Polynomial([0.0, -2 * 0.999, 1.0]) + 2.0, 0.999),
    (np.polynomial.Polynomial([2.0, -2 * 0.001, 1.0, 0.5]), None),
])
def test_a_dip_between_positive_ends_is_found(search, p, theta):
    f0, d0, f1, d1 = ends_of(p)
    assert f0 > 0 and f1 > 0
    expected = reference_minimum(f0, d0, f1, d1)
    assert expected[0] and (theta is None or expected[1] == pytest.approx(theta))
    found, got_theta, value = search.hermite(f0, d0, f1, d1)
    assert found
    assert got_theta == pytest.approx(expected[1], abs=1e-12) and value == pytest.approx(expected[2], abs=1e-12)
    assert value < min(f0, f1)


# ------------------------------------------------------------------ which dips are searched

def reference_plan(search, f0, r0, f1, r1, h, running):
    """The rule as <prefix>_integrator.h states it, on the reference minimum (plan, theta, bottom, lo, hi)."""
    c = search.constants
    found, theta, bottom = reference_minimum(f0, h * r0, f1, h * r1)
    if not found:
        return DIP_NONE, None, None, None, None
    ends = min(f0, f1)
    gain = ends - bottom
    if not gain > c["EXTREMA_GAIN"] * abs(ends):
        return DIP_NONE, None, None, None, None
    if bottom - (c["EXTREMA_DEPTH"] - 1.0) * gain > running:     # even that deep it would not reach
        return DIP_NONE, None, None, None, None
    if gain < c["EXTREMA_SHALLOW"] * abs(ends):
        return DIP_SHALLOW, theta, bottom, None, None
    return (DIP_SEARCH, theta, bottom, max(0.0, theta - c["EXTREMA_BRACKET"]),
            min(1.0, theta + c["EXTREMA_BRACKET"]))


def assert_plan(search, f0, r0, f1, r1, h, running):
    expected = reference_plan(search, f0, r0, f1, r1, h, running)
    got = search.plan(f0, r0, f1, r1, h, running)
    assert got[0] == expected[0], (f0, r0, f1, r1, h, running, got, expected)
    for value, reference in zip(got[1:], expected[1:]):
        if reference is not None:
            assert value == pytest.approx(reference, abs=1e-9)
    return got


def test_an_entry_falling_at_both_ends_of_the_step_can_still_dip_inside(search):
    # p' = -3 (s - 0.2)(s - 0.95): falling at both ends, minimum at s = 0.2 (0.947), maximum at 0.95,
    # p(0) = 1, p(1) = 1.155 (in step fractions)
    p = np.polynomial.Polynomial([1.0, -0.57, 1.725, -1.0])
    f0, d0, f1, d1 = ends_of(p)
    h = 0.25
    assert d0 < 0 and d1 < 0 and p(0.2) < min(f0, f1)
    got = assert_plan(search, f0, d0 / h, f1, d1 / h, h, running=min(f0, f1))
    assert got[0] == DIP_SEARCH and got[1] == pytest.approx(0.2) and got[2] == pytest.approx(p(0.2))
    assert (got[3], got[4]) == pytest.approx((0.05, 0.35))


def test_an_entry_rising_then_falling_has_no_interior_minimum(search):
    p = np.polynomial.Polynomial([1.0, 1.0, -2.0])      # a maximum only
    f0, d0, f1, d1 = ends_of(p)
    assert d0 > 0 and d1 < 0
    assert search.plan(f0, d0, f1, d1, 1.0, -np.inf)[0] == DIP_NONE
    assert search.plan(f0, d0, f1, d1, 1.0, np.inf)[0] == DIP_NONE


def test_the_gain_depth_and_shallow_rules_and_the_bracket(search):
    c = search.constants
    # a dip of relative depth g below its ends: p(s) = 1 - 4 g s (1 - s) on a step of size h
    h = 0.5
    for g, running, plan in [(0.5, 1.0, DIP_SEARCH), (2e-3, 1.0, DIP_SHALLOW),
                             (0.5 * c["EXTREMA_GAIN"], 1.0, DIP_NONE),
                             # bottom 0.5, gain 0.5: reaches down to 0.5 - (DEPTH - 1) 0.5 at most
                             (0.5, 0.5 - (c["EXTREMA_DEPTH"] - 1.0) * 0.5 - 1e-6, DIP_NONE),
                             (0.5, 0.5 - (c["EXTREMA_DEPTH"] - 1.0) * 0.5 + 1e-6, DIP_SEARCH)]:
        p = np.polynomial.Polynomial([1.0, -4 * g, 4 * g])
        f0, d0, f1, d1 = ends_of(p)
        got = assert_plan(search, f0, d0 / h, f1, d1 / h, h, running)
        assert got[0] == plan, (g, running)
    # brackets clipped at the step's ends, for minima near either end
    for theta in (0.05, 0.5, 0.95):
        p = np.polynomial.Polynomial([theta ** 2 + 0.05, -2 * theta, 1.0])     # (s - theta)^2 + 0.05
        f0, d0, f1, d1 = ends_of(p)
        got = assert_plan(search, f0, d0 / h, f1, d1 / h, h, 1.0)
        assert got[0] == DIP_SEARCH
        assert got[3] == pytest.approx(max(0.0, theta - c["EXTREMA_BRACKET"]))
        assert got[4] == pytest.approx(min(1.0, theta + c["EXTREMA_BRACKET"]))


def test_random_steps_follow_the_documented_rule(search):
    rng = np.random.default_rng(7)
    seen = set()
    for _ in range(600):
        f0, f1 = rng.uniform(0.5, 2.0, 2)
        r0, r1 = rng.normal(0.0, 4.0, 2)
        h = rng.uniform(0.05, 1.0)
        running = min(f0, f1) - rng.exponential(0.3)
        seen.add(assert_plan(search, f0, r0, f1, r1, h, running)[0])
    assert seen == {DIP_NONE, DIP_SHALLOW, DIP_SEARCH}


# ------------------------------------------------------------------ the Brent search

def smooth_minima(count, seed):
    """(minimiser, function, bracket, guess) as the integrator would search them: a guess near the
    minimiser, the bracket EXTREMA_BRACKET = 0.15 each side of the guess inside [0, 1]."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        # minimisers within a few tol of the step's ends: see the next test (the evaluation cap decides there)
        star = rng.uniform(0.01, 0.99)
        guess = min(max(star + rng.uniform(-0.05, 0.05), 0.0), 1.0)
        c3 = rng.uniform(-2.0, 2.0)
        yield (star, lambda t, star=star, c3=c3: (t - star) ** 2 + c3 * (t - star) ** 3,
               (max(0.0, guess - 0.15), min(1.0, guess + 0.15)), guess)


def test_brent_finds_the_minimum_evaluating_only_inside_its_bracket_and_never_twice_in_a_place(search):
    """Brent's method: the result within 2 tol of the minimiser, every evaluation inside [a, b],
    and no two evaluations closer than tol (each one is a full evaluation of the model; a
    forced minimal step taken the wrong way lands on a point already evaluated)."""
    tol, cap = search.constants["EXTREMA_TOLERANCE"], search.constants["EXTREMA_EVALUATIONS"]
    for star, function, (a, b), guess in smooth_minima(200, seed=3):
        theta, calls = search.brent(function, a, b, guess)
        assert abs(theta - star) <= 2 * tol, (star, a, b, guess, theta)
        assert len(calls) <= cap
        assert min(calls) >= a and max(calls) <= b
        spacing = np.diff(np.sort(calls)).min()
        assert spacing >= tol * (1 - 1e-9), (star, a, b, guess, sorted(calls))


@pytest.mark.parametrize("star", [0.0, 0.5e-4, 0.3 - 0.5e-4, 0.3, 0.31])
def test_brent_with_the_minimum_at_or_beyond_a_bracket_end(search, star):
    """The minimiser at, within tol of, or outside the end of the bracket [0, 0.3]: the search goes
    towards that end, stays inside, and never evaluates two points closer than tol."""
    tol = search.constants["EXTREMA_TOLERANCE"]
    a, b = 0.0, 0.3
    theta, calls = search.brent(lambda t: (t - star) ** 2, a, b, 0.15)
    end = a if star < 0.15 else b
    assert abs(theta - end) < abs(0.15 - end) / 10          # moved most of the way from the guess
    assert (theta - 0.15) * (end - 0.15) > 0
    assert min(calls) >= a and max(calls) <= b
    assert np.diff(np.sort(calls)).min() >= tol * (1 - 1e-9)
    # nothing it evaluated is lower than what it returns
    assert (theta - star) ** 2 <= min((t - star) ** 2 for t in calls)


def test_a_brent_search_stops_at_its_evaluation_cap(search):
    """EXTREMA_EVALUATIONS bounds one search's interpolant evaluations (each is a full evaluation of the
    model): with the minimum at the end of the bracket, where golden-section steps converge slowly,
    the search uses exactly that many and stops."""
    cap = search.constants["EXTREMA_EVALUATIONS"]
    for star in (0.0, 0.3):
        theta, calls = search.brent(lambda t: (t - star) ** 2, 0.0, 0.3, 0.15)
        assert len(calls) == cap, (star, len(calls))

