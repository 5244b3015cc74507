"""mmgen verify: the printed-equation check, the printed controller, the CLI.

- the printed controller's C (both backends) evaluates the transcription in
  mmgen.printed exactly as Python floats do;
- two exact derivations (CasADi and sympy backends) match each other in
  every row, Theorem 2 included: the check does not invent mismatches;
- a printed term altered here (not in the product) is reported, with the
  obstacle family it sits in; the symbolic check sees it too;
- the composition gaps sympy reports for G_i(m+2) are the numeric
  difference between the chain rule and the printed formula;
- the command's JSON schema and exit statuses, run as a subprocess.
"""
from __future__ import annotations

import json

import numpy as np
import pytest

import mmgen
from mmgen import printed, sampling, verify
from mmgen.layout import terms_layout
from mmgen.mathops import FloatOps

from support import run_mmgen

SMALL = (2, 2, 1, 1)


def python_printed(shape, x, p):
    """Printed terms and controls of every robot from the transcription, in plain floats."""
    T = terms_layout(shape)
    terms, controls = [], []
    for view in printed.robot_views(FloatOps, shape, [float(v) for v in x], [float(v) for v in p]):
        t = printed.robot_terms(FloatOps, view)
        row = np.zeros(T.size)
        row[T["f_1"].offset], row[T["f_2"].offset] = t["f_1"], t["f_2"]
        for m in range(shape.bodies):
            row[T["f_body"].index(m, 0)], row[T["f_body"].index(m, 1)] = t["f_x"][m], t["f_y"][m]
            row[T["g_theta"].index(m)] = t["g_theta"][m]
            row[T["g_omega"].index(m)] = t["g_omega"][m]
            row[T["G_omega"].index(m)] = t["G_omega"][m]
        row[T["g_v"].offset], row[T["G_1"].offset] = t["g_v"], t["G_1"]
        terms.append(row)
        controls += t["controls"]
    return np.concatenate(terms), np.array(controls)


def rows_by_key(report):
    return {(r.term, r.m, r.index): r for r in report.rows}


@pytest.mark.parametrize("shape_tuple,backend", [((1, 1, 0, 0), "casadi"), ((2, 2, 1, 1), "casadi"),
                                                 ((2, 2, 1, 1), "sympy"), ((3, 2, 2, 2), "casadi")])
def test_printed_controller_evaluates_the_transcription(make_solver, shape_tuple, backend):
    shape = mmgen.Shape(*shape_tuple)
    solver = make_solver(*shape_tuple, backend=backend, controller="printed")
    exact = make_solver(*shape_tuple)
    p, states = sampling.random_problem(shape, seed=7, states=6)
    for x in states:
        out = solver.evaluate(x, p)
        terms, controls = python_printed(shape, x, p)
        np.testing.assert_allclose(out["terms"], terms, rtol=1e-11, atol=1e-13)
        np.testing.assert_allclose(out["controls"], controls, rtol=1e-11, atol=1e-13)
        # L, its gradient and system (1) stay exact; only the accelerations are the printed ones
        ref = exact.evaluate(x, p)
        np.testing.assert_allclose(out["gradient"], ref["gradient"], rtol=1e-13, atol=1e-14)
        np.testing.assert_allclose(out["lyapunov"], ref["lyapunov"], rtol=1e-14)
        n, rs = shape.n, shape.robot_state_size
        for i in range(shape.N):
            np.testing.assert_allclose(out["xdot"][i * rs:i * rs + n + 3], ref["xdot"][i * rs:i * rs + n + 3],
                                       rtol=1e-13, atol=1e-14)
            np.testing.assert_allclose(out["xdot"][i * rs + n + 3:(i + 1) * rs],
                                       controls[i * (n + 2):(i + 1) * (n + 2)], rtol=1e-11, atol=1e-13)


def test_exact_stays_the_default_and_printed_is_separate():
    from mmgen.emit import CodegenConfig, render

    shape = mmgen.Shape(*SMALL)
    assert CodegenConfig(shape).controller == "exact"
    exact = render(CodegenConfig(shape))
    other = render(CodegenConfig(shape, controller="printed"))
    source = exact.files[f"{shape.name}.c"]
    assert "printed" not in source
    assert "k_printed_body_rod" in other.files[f"{shape.name}_printed.c"]
    assert render(CodegenConfig(shape)).files == exact.files          # deterministic
    assert render(CodegenConfig(shape, controller="printed")).files == other.files


def test_two_exact_derivations_match_in_every_row():
    report = verify.run_check(mmgen.Shape(*SMALL), samples=12, seed=3, steps=10,
                              candidate=("sympy", "exact"))
    assert report.rows
    bad = [(r.term, r.index, r.max_rel_error) for r in report.rows if r.verdict != "match"]
    assert bad == []
    t2 = [r for r in report.rows if r.check == "Theorem 2"]
    assert len(t2) == 2 and all(r.max_ldot <= 0 and r.violations == 0 for r in t2)


@pytest.fixture(scope="module")
def paper_report():
    return verify.run_check(mmgen.Shape(*SMALL), samples=20, seed=1, steps=10)


def test_paper_check_rows_cover_every_printed_term_and_index(paper_report):
    n, B = SMALL[1], SMALL[1] + 1
    keys = {(r.term, r.m) for r in paper_report.rows if r.check == "printed term"}
    expected = {("f_i1", None), ("f_i2", None), ("g_i0", 0), ("g_i1", 1), ("g_i(n+1)", None),
                ("G_i1", None), ("u_i1", None), ("Ldot", None)}
    for m in range(B):
        expected |= {("f_i(2m+3)", m), ("f_i(2m+4)", m), ("g_i(n+m+2)", m), ("G_i(m+2)", m), ("u_i(m+2)", m)}
    expected |= {("g_im", m) for m in range(2, n + 1)}
    assert keys == expected
    assert all(r.samples == 20 for r in paper_report.rows if r.check == "printed term")


def test_paper_check_theorem2_holds_on_the_exact_loop_only(paper_report):
    t2 = {r.loop: r for r in paper_report.rows if r.check == "Theorem 2"}
    assert t2["exact"].verdict == "match" and t2["exact"].max_ldot <= 0
    # the printed G_i(m+2) lacks chain-rule parts (sympy), so the identity cannot hold
    assert t2["printed"].verdict == "mismatch"


def test_composition_gaps_are_the_numeric_difference(make_solver):
    """sympy's (chain rule - printed) of G_i(m+2) evaluated at the exact f, g = exact G - printed formula."""
    import sympy as sp

    shape = mmgen.Shape(*SMALL)
    exact = make_solver(*SMALL)
    gaps = verify.CompositionGaps(shape.n)
    assert gaps.is_zero(0) and gaps.is_zero(1 + shape.n)
    assert not any(gaps.is_zero(1 + m) for m in range(shape.n))
    p, states = sampling.random_problem(shape, seed=5, states=3)
    sc = mmgen.model.ParameterView(shape, list(p))
    for x in states:
        terms = exact.terms(x, p).reshape(shape.N, -1)
        for i in range(shape.N):
            t = verify.common._split_terms(shape, terms[i])
            _, _, theta, v, omega = mmgen.model.split_robot_state(shape, x, i)
            view = printed.RobotView(0, 0, list(theta), v, list(omega), None, None, sc.robot(i).link_length, [],
                                     [], [], [], [], sc.delta(i))
            formula = printed.composed_terms(FloatOps, view, t["f_1"], t["f_2"], t["f_x"], t["f_y"],
                                             t["g_theta"], t["g_v"], t["g_omega"])
            S = mmgen.model.absolute_angles(list(theta))
            values = {gaps.f1: t["f_1"], gaps.f2: t["f_2"]}
            values.update(zip(gaps.fx, t["f_x"]))
            values.update(zip(gaps.fy, t["f_y"]))
            values.update(zip(gaps.g[1:], t["g_theta"][1:]))
            values.update(zip(gaps.S, S))
            values.update({sp.Symbol(f"l{k}", positive=True): sc.robot(i).link_length[k] for k in range(shape.bodies)})
            for m in range(shape.bodies):
                gap = float(gaps.gap(1 + m).xreplace(values))
                assert gap == pytest.approx(t["G_omega"][m] - formula["G_omega"][m], rel=1e-9, abs=1e-12)


def test_altered_printed_term_is_reported(monkeypatch, tmp_path):
    """Drop the '1 +' of g_i(n+1) and flip the sign of the printed lower-wall summand of f_i(2m+4)."""
    monkeypatch.setattr(printed, "g_i_n1", lambda F_i, beta_i1, U_i1: beta_i1 * F_i / U_i1 ** 2)
    monkeypatch.setattr(printed, "wall_brace_y", lambda alpha, W: -alpha[1] / W[1] ** 2 - alpha[3] / W[3] ** 2)
    report = verify.run_check(mmgen.Shape(*SMALL), samples=10, seed=1, steps=5, output=tmp_path)
    rows = rows_by_key(report)
    assert rows[("g_i(n+1)", None, "-")].verdict == "mismatch"
    assert rows[("u_i1", None, "-")].verdict == "mismatch"
    for m in range(SMALL[1] + 1):
        row = rows[("f_i(2m+4)", m, f"m={m}")]
        assert row.verdict == "mismatch"
        assert "walls" in row.cause
    # untouched terms still agree
    assert rows[("g_i(n+m+2)", 0, "m=0")].verdict == "match"
    assert rows[("f_i1", None, "-")].verdict == "match"


def test_unaltered_paper_terms_that_are_derivatives_match(paper_report):
    rows = rows_by_key(paper_report)
    for key in [("f_i1", None, "-"), ("f_i2", None, "-"), ("g_i(n+1)", None, "-"), ("g_im", 2, "m=2")]:
        assert rows[key].verdict == "match", key
    assert rows[("g_i(n+1)", None, "-")].max_rel_error < 1e-12


def test_symbolic_check_sees_zero_and_nonzero(monkeypatch):
    shape = mmgen.Shape(1, 2, 1, 1)
    p, states = sampling.random_problem(shape, seed=2, states=1)
    check = verify.SymbolicCheck(shape, p, states[0])
    assert check.compare("f_i1", 0, None) == "zero"
    assert check.compare("g_i(n+1)", 0, None) == "zero"
    assert check.compare("g_im", 0, 2) == "zero"
    # the paper's g_i1 has S_i,2n-1 where the derivative has its square
    assert check.compare("g_i1", 0, 1) == "nonzero"
    # an altered printed term (the across-axis sign of f_i(2m+3)'s ellipse summand flipped) is seen
    original = printed.ellipse_brace_x

    def altered(e, x_im, y_im, r_m):
        across = (y_im - e.o2) * e.cos_psi - (x_im - e.o1) * e.sin_psi
        return original(e, x_im, y_im, r_m) + 2 * e.gamma / e.EO ** 2 * across / (e.B + r_m) ** 2 * e.sin_psi

    assert check.compare("f_i(2m+3)", 0, 1) == "nonzero"      # (its rod part, as transcribed)
    masked = verify.SymbolicCheck(shape, p, states[0], without=("rods",))
    assert masked.compare("f_i(2m+3)", 0, 1) == "zero"
    monkeypatch.setattr(printed, "ellipse_brace_x", altered)
    masked = verify.SymbolicCheck(shape, p, states[0], without=("rods",))
    assert masked.compare("f_i(2m+3)", 0, 1) == "nonzero"


# ------------------------------------------------------------------ the paper's verdicts, pinned

# Every row of the report at N = 2, n = 2, q = 1, z = 1 on the unaltered transcription:
# (term, index) -> (verdict, cause, transcription, families that differ numerically).
# What docs/paper-check.md "What the check finds in the paper" states, row by row; a printed term that is
# "repaired" or mistyped in mmgen.printed changes a verdict, a cause or a family here.
WALLS, ELLIPSES, RODS, OTHERS, LIMITS = "walls", "ellipses", "rods", "other robots", "limits"
PINNED = {
    ("f_i1", "-"): ("match", "", "printed", ()),
    ("f_i2", "-"): ("match", "", "printed", ()),
    **{("f_i(2m+3)", f"m={m}"): ("mismatch", "in rods", "reconstructed", (RODS,)) for m in range(3)},
    **{("f_i(2m+4)", f"m={m}"): ("mismatch", "in ellipses, rods", "printed", (ELLIPSES, RODS)) for m in range(3)},
    ("g_i0", "m=0"): ("match", "", "printed", ()),
    ("g_i1", "m=1"): ("mismatch", "S_i,2n-1 where the derivative has S_i,2n-1^2", "printed", (LIMITS,)),
    ("g_im", "m=2"): ("match", "", "printed", ()),
    ("g_i(n+1)", "-"): ("match", "", "printed", ()),
    **{("g_i(n+m+2)", f"m={m}"): ("match", "", "reconstructed", ()) for m in range(3)},
    ("G_i1", "-"): ("mismatch", "inherited from f and g", "printed", None),
    ("G_i(m+2)", "m=0"): ("mismatch", "chain rule through bodies 1..2 missing + inputs", "printed", None),
    ("G_i(m+2)", "m=1"): ("mismatch", "chain rule through body 2 missing + inputs", "printed", None),
    ("G_i(m+2)", "m=2"): ("mismatch", "inherited from f and g", "printed", None),
    ("u_i1", "-"): ("mismatch", "inherited from G and g", "printed", None),
    **{("u_i(m+2)", f"m={m}"): ("mismatch", "inherited from G and g", "printed", None) for m in range(3)},
    ("Ldot", "formula, exact loop"): ("mismatch", "inherited from f and g", "printed", None),
    ("Ldot", "formula, printed loop"): ("mismatch", "G_i(m+2) formula (+ its inputs)", "printed", None),
}
ALL_FAMILIES = (WALLS, ELLIPSES, RODS, OTHERS, LIMITS)


def numeric_families(row):
    """(differing, agreeing) families from the first diagnosis line 'differs in the A (..), B (..) part(s); C, D agree'."""
    import re

    line = next((d for d in row.diagnosis if d.startswith("differs in the ")), None)
    if line is None:
        return (), ALL_FAMILIES
    differ, agree = line[len("differs in the "):].split("; ")
    differ = tuple(re.sub(r" \(max rel [^)]*\)", "", part).strip() for part in re.sub(r" parts?$", "", differ).split(", "))
    agree = tuple(part.strip() for part in agree[:-len(" agree")].split(", "))
    return differ, agree


def test_every_row_verdict_and_cause_on_the_paper_terms(paper_report):
    rows = [r for r in paper_report.rows if r.check == "printed term"]
    assert {(r.term, r.index) for r in rows} == set(PINNED)
    assert len(rows) == len(PINNED)
    for r in rows:
        verdict, cause, transcription, families = PINNED[(r.term, r.index)]
        assert (r.verdict, r.cause, r.transcription) == (verdict, cause, transcription), (r.term, r.index)
        if verdict == "mismatch":
            assert r.max_rel_error > 1e-3, (r.term, r.index)
            if r.term != "Ldot":
                assert r.robots == [1, 2] and r.mismatching_samples == r.samples == 20, (r.term, r.index)
        else:
            assert r.max_rel_error < 1e-10 and r.mismatching_samples == 0, (r.term, r.index)
        # each slip hypothesis the check tests numerically holds for the transcription as it is
        # (a changed transcription of an already mismatching summand shows here, not in the verdict)
        slips = [d for d in r.diagnosis if "confirmed on" in d]
        assert not any("NOT confirmed" in d for d in slips), (r.term, r.index, slips)
        if (r.term, r.verdict) in (("f_i(2m+3)", "mismatch"), ("f_i(2m+4)", "mismatch")):
            assert len(slips) == len(families), (r.term, r.index, slips)
        if families is not None:
            differ, agree = numeric_families(r)
            assert differ == families, (r.term, r.index, differ)
            assert set(differ) | set(agree) == set(ALL_FAMILIES) and not set(differ) & set(agree)


def test_theorem_2_rows_pinned(paper_report):
    t2 = {r.loop: r for r in paper_report.rows if r.check == "Theorem 2"}
    assert set(t2) == {"exact", "printed"}
    exact, printed_loop = t2["exact"], t2["printed"]
    assert exact.verdict == "match" and exact.violations == 0 and exact.max_ldot < 0
    assert exact.cause == f"max Ldot {exact.max_ldot:.3g}; Ldot > 0 at 0 states"
    assert printed_loop.verdict == "mismatch" and printed_loop.violations > 0 and printed_loop.max_ldot > 0
    assert printed_loop.cause == f"max Ldot {printed_loop.max_ldot:.3g}; Ldot > 0 at {printed_loop.violations} states"


# sympy's verdict per (term, m) on the whole L and with one family's weights alone, at N = 2:
# the other-robot (partner) summands, which need a second robot to exist, are zero everywhere.
SYMBOLIC_TERMS = [("f_i1", None), ("f_i2", None)] + [(t, m) for m in range(3) for t in ("f_i(2m+3)", "f_i(2m+4)")] \
    + [("g_i0", 0), ("g_i1", 1), ("g_im", 2), ("g_i(n+1)", None)] + [("g_i(n+m+2)", m) for m in range(3)]
SYMBOLIC_NONZERO = {
    None: {("f_i(2m+3)", m) for m in range(3)} | {("f_i(2m+4)", m) for m in range(3)} | {("g_i1", 1)},
    OTHERS: set(),
    ELLIPSES: {("f_i(2m+4)", m) for m in range(3)},
}


@pytest.mark.parametrize("family", [None, OTHERS, ELLIPSES], ids=["whole L", "other robots", "ellipses"])
def test_symbolic_verdicts_pinned_at_two_robots(family):
    shape = mmgen.Shape(*SMALL)
    p, states = sampling.random_problem(shape, seed=1, states=1)
    without = () if family is None else [f for f in verify.FAMILIES if f != family]
    check = verify.SymbolicCheck(shape, p, states[0], without=without)
    for term, m in SYMBOLIC_TERMS:
        expected = "nonzero" if (term, m) in SYMBOLIC_NONZERO[family] else "zero"
        assert [check.compare(term, i, m) for i in range(shape.N)] == [expected] * shape.N, (family, term, m)


# ------------------------------------------------------------------ CLI

CLI_SHAPE = ["--robots", "1", "--links", "2", "--ellipses", "1", "--rods", "1", "--samples", "8", "--steps", "4"]


def test_cli_json_schema():
    result = run_mmgen("verify", *CLI_SHAPE, "--json")
    assert result.returncode == 0, result.stderr
    rows = json.loads(result.stdout)
    assert isinstance(rows, list) and rows
    names = {r["term"] for r in rows}
    assert {"f_i1", "f_i2", "f_i(2m+3)", "f_i(2m+4)", "g_i1", "g_im", "g_i(n+1)", "g_i(n+m+2)", "G_i1",
            "G_i(m+2)", "u_i1", "u_i(m+2)", "Ldot"} <= names
    for r in rows:
        assert {"term", "m", "verdict", "max_rel_error", "samples"} <= set(r)
        assert r["verdict"] in ("match", "mismatch")
        assert r["m"] is None or isinstance(r["m"], int)
        assert isinstance(r["samples"], int) and r["samples"] >= 8
        assert isinstance(r["max_rel_error"], (int, float, str))
    f_rows = [r for r in rows if r["term"] == "f_i(2m+4)"]
    assert sorted(r["m"] for r in f_rows) == [0, 1, 2]
    loops = {r["loop"] for r in rows if r["check"] == "Theorem 2"}
    assert loops == {"exact", "printed"}


def test_cli_table_and_strict_exit():
    plain = run_mmgen("verify", *CLI_SHAPE)
    assert plain.returncode == 0, plain.stderr
    assert "G_i(m+2)" in plain.stdout and "mismatch" in plain.stdout
    assert "Theorem 2" in plain.stdout
    strict = run_mmgen("verify", *CLI_SHAPE, "--strict")
    assert strict.returncode == 1
    assert strict.stdout.splitlines()[0] == plain.stdout.splitlines()[0]


@pytest.mark.parametrize("args,expect", [
    (["--samples", "0"], "samples"),
    (["--robots", "0"], "robots"),
    (["--dt", "-1"], "--dt"),
    (["--tolerance", "0"], "--tolerance"),
    (["--symbolic", "--robots", "4"], "--symbolic"),
    (["--seed", "x"], "seed"),
])
def test_cli_bad_input_is_one_line_and_exit_2(args, expect):
    result = run_mmgen("verify", *args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and expect in lines[0], result.stderr
    assert "Traceback" not in result.stderr


def test_generate_printed_controller_from_the_command_line(tmp_path):
    result = run_mmgen("--robots", "1", "--links", "2", "--ellipses", "1", "--rods", "0",
                       "--controller", "printed", "-o", tmp_path)
    assert result.returncode == 0, result.stderr
    folder = tmp_path / "mm_N1_n2_q1_z0_printed"
    assert (folder / "libmm_N1_n2_q1_z0_printed.so").exists()
    assert "controller printed" in result.stdout


def test_a_term_off_at_a_single_state_and_robot_is_a_mismatch():
    """The verdict rule itself: one entry of 7 states x 3 robots off by 1e-6 relative, tolerance 1e-9."""
    rng = np.random.default_rng(3)
    exact = rng.uniform(0.5, 2.0, (7, 3))
    candidate = exact.copy()
    candidate[4, 1] *= 1 + 1e-6
    row = verify.terms._compare("g_i(n+1)", None, "-", candidate, exact, 1e-9)
    assert row.verdict == "mismatch"
    assert (row.samples, row.mismatching_samples, row.robots) == (7, 1, [2])
    assert row.max_rel_error == pytest.approx(1e-6, rel=1e-6)
    assert row.max_abs_error == pytest.approx(exact[4, 1] * 1e-6, rel=1e-6)
    within = exact * (1 + 1e-10)                        # every entry off, but inside the tolerance
    assert verify.terms._compare("g_i(n+1)", None, "-", within, exact, 1e-9).verdict == "match"
