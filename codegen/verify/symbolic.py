"""``--symbolic``: each printed f and g term against sympy's derivative of L, and the verdicts of G and u that follow.

A verdict is "zero" (the difference simplifies to zero in every region of
the state space that matters), "nonzero" (a sampled state is a witness) or
"undecided".  Kept apart from :mod:`.terms` because it is optional and slow
(minutes beyond the shapes of ``SYMBOLIC_LIMITS``), and it needs nothing of
the numeric comparison but the rows it filled in and the obstacle families.
"""
from __future__ import annotations

import itertools

from .. import model, printed
from ..layout import parameter_layout
from ..mathops import FloatOps, SympyOps
from ..shape import Shape
from .common import FAMILIES


class RegionOps(SympyOps):
    """SympyOps with the saturation and |.| resolved to one branch (one region of the state space).

    ``rod_branch`` maps a symbol of rod k (its a_k1) to "low" (lambda < 0),
    "high" (lambda > 1) or "inside"; ``signs`` maps an angle symbol to +-1.
    """

    def __init__(self, rod_branch: dict, signs: dict):
        super().__init__()
        self.rod_branch, self.signs = rod_branch, signs

    def clip01(self, x):
        for key, branch in self.rod_branch.items():
            if key in x.free_symbols:
                return {"low": 0, "high": 1, "inside": x}[branch]
        return super().clip01(x)

    def fabs(self, x):
        if x in self.signs:
            return self.signs[x] * x
        return super().fabs(x)


class SymbolicCheck:
    """Each printed f and g term against sympy's derivative of L, region by region.

    ``without`` names weight families (keys of FAMILIES) set to zero.
    L is built once per region with the body centres as independent symbols
    (so f_i,2m+3 = dL/dx_im is the partial the paper means), the rod
    saturations and |th_im| fixed to one branch.  The avoidance values and
    the radius square roots are replaced by symbols on both sides (a zero
    after that is a zero before it); then the difference is expanded.  A
    difference that does not vanish is evaluated at a sampled state: a
    nonzero value there is the witness.
    """

    def __init__(self, shape: Shape, p_value, x_value, without=()):
        import sympy as sp

        self.sp, self.shape = sp, shape
        N, n, B = shape.N, shape.n, shape.bodies
        self.P = parameter_layout(shape)
        self.x = list(sp.symbols(f"x0:{shape.state_size}", real=True))
        self.p = list(sp.symbols(f"p0:{self.P.size}", real=True))
        floor = self.P["limit_floor"]
        self.p[floor.offset:floor.offset + floor.size] = [sp.Integer(0)] * floor.size   # the paper's L
        for family in without:                                  # weight families switched off
            for name in FAMILIES[family]:
                f = self.P[name]
                self.p[f.offset:f.offset + f.size] = [sp.Integer(0)] * f.size
        self.C = [[(sp.Symbol(f"X{i}_{m}", real=True), sp.Symbol(f"Y{i}_{m}", real=True))
                   for m in range(B)] for i in range(N)]
        self.e = [[sp.Symbol(f"e{i}_{r}", real=True) for r in range(n + 2)] for i in range(N)]
        q_state, nu = model.split_state(shape, self.x)
        self.q_state, self.nu = q_state, nu
        self.kinetic = {self.e[i][r]: nu[i][r] ** 2 / 2 for i in range(N) for r in range(n + 2)}
        # the witness point: a sampled state, its body centres, its parameters
        sc = model.ParameterView(shape, list(p_value))
        point = {s: sp.Rational(float(v)) for s, v in zip(self.p, p_value) if s.is_Symbol}
        point.update({s: sp.Rational(float(v)) for s, v in zip(self.x, x_value)})
        qv, _ = model.split_state(shape, list(x_value))
        for i in range(N):
            for m, (cx, cy) in enumerate(model.body_centres(FloatOps, qv[i][0], qv[i][1],
                                                            sc.robot(i).link_length, qv[i][2:])):
                point[self.C[i][m][0]], point[self.C[i][m][1]] = sp.Rational(cx), sp.Rational(cy)
        self.point = point
        self._regions = {}

    @staticmethod
    def _rational(sp, expr):
        expr = sp.sympify(expr)
        return expr.xreplace({f: sp.Rational(str(f)) for f in expr.atoms(sp.Float)})

    def _region(self, key):
        """(L, printed terms per robot, atom map) for one region key."""
        if key in self._regions:
            return self._regions[key]
        sp, sh = self.sp, self.shape
        rod_branch, sign = key
        rods = {self.p[self.P["rod"].index(k, 0)]: b for k, b in zip(range(sh.z), rod_branch)}
        signs = {}
        for i in range(sh.N):
            for m, s in zip(range(2, sh.n + 1), sign):
                signs[self.q_state[i][2 + m]] = s
        ops = RegionOps(rods, signs)
        L, _ = model.lyapunov_parts(ops, sh, self.q_state, self.e, self.p, centres=self.C)
        L = self._rational(sp, L)
        views = printed.robot_views(ops, sh, self.x, self.p, centres=self.C)
        terms = [{k: self._rational_tree(v) for k, v in printed.robot_terms(ops, view).items()}
                 for view in views]
        atoms = {}
        for view in views:
            values = list(view.U) + list(view.S)
            for body in view.bodies:
                values += body.W + [e.EO for e in body.ellipses] + [r.RO for r in body.rods]
                values += [o.MO for o in body.partners]
            for value in values:
                value = self._rational(sp, value)
                if value not in atoms and not value.is_Number:
                    atoms[value] = sp.Symbol(f"A{len(atoms)}", real=True)
        roots = {a: sp.Symbol(f"R{k}", positive=True)
                 for k, a in enumerate(sorted(L.atoms(sp.Pow), key=str)) if a.exp == sp.Rational(1, 2)}
        atoms = {a.xreplace(roots): s for a, s in atoms.items()}
        self._regions[key] = (L, terms, atoms, roots)
        return self._regions[key]

    def _rational_tree(self, value):
        if isinstance(value, list):
            return [self._rational(self.sp, v) for v in value]
        return self._rational(self.sp, value)

    def regions(self, rods_matter: bool, signs_matter: bool):
        sh = self.shape
        rod_options = list(itertools.product(("inside", "low", "high"), repeat=sh.z)) if rods_matter \
            else [("inside",) * sh.z]
        sign_options = list(itertools.product((1, -1), repeat=sh.n - 1)) if signs_matter \
            else [(1,) * (sh.n - 1)]
        if rods_matter and signs_matter:
            return [(r, sign_options[0]) for r in rod_options] + [(rod_options[0], s) for s in sign_options[1:]]
        return [(r, s) for r in rod_options for s in sign_options]

    def _exact(self, L, term, i, m):
        sp = self.sp
        q = self.q_state[i]
        if term == "f_i1":
            d = sp.diff(L, q[0])
        elif term == "f_i2":
            d = sp.diff(L, q[1])
        elif term == "f_i(2m+3)":
            d = sp.diff(L, self.C[i][m][0])
        elif term == "f_i(2m+4)":
            d = sp.diff(L, self.C[i][m][1])
        elif term in ("g_i0", "g_i1", "g_im"):
            d = sp.diff(L, q[2 + m])
        elif term == "g_i(n+1)":
            d = sp.diff(L, self.e[i][0])
        elif term == "g_i(n+m+2)":
            d = sp.diff(L, self.e[i][1 + m])
        else:
            raise KeyError(term)
        return d.xreplace(self.kinetic)

    @staticmethod
    def _printed(terms, term, m):
        return {"f_i1": lambda: terms["f_1"], "f_i2": lambda: terms["f_2"],
                "f_i(2m+3)": lambda: terms["f_x"][m], "f_i(2m+4)": lambda: terms["f_y"][m],
                "g_i0": lambda: terms["g_theta"][0], "g_i1": lambda: terms["g_theta"][1],
                "g_im": lambda: terms["g_theta"][m], "g_i(n+1)": lambda: terms["g_v"],
                "g_i(n+m+2)": lambda: terms["g_omega"][m]}[term]()

    def compare(self, term, i, m):
        """'zero', 'nonzero' (with a witness) or 'undecided' over every region that matters."""
        sp = self.sp
        rods_matter = term in ("f_i(2m+3)", "f_i(2m+4)") and self.shape.z > 0
        signs_matter = term in ("g_im",) and self.shape.n >= 2
        verdict = "zero"
        for key in self.regions(rods_matter, signs_matter):
            L, terms, atoms, roots = self._region(key)
            difference = sp.sympify(self._printed(terms[i], term, m)) - self._exact(L, term, i, m)
            reduced = sp.expand(difference.xreplace(roots).xreplace(atoms))
            if reduced == 0:
                continue
            value = abs(complex(difference.xreplace(self.point).evalf(30)))
            if value > 1e-20:
                return "nonzero"
            verdict = "undecided"
        return verdict


def _symbolic_verdicts(rows, shape, p, states, progress):
    """sympy verdict of every f and g row; for a mismatch, also family by family."""
    check = SymbolicCheck(shape, p, states[0])
    by_family = {}
    termwise = {}

    def verdict(chk, row):
        found = [chk.compare(row.term, i, row.m) for i in range(shape.N)]
        return "nonzero" if "nonzero" in found else "undecided" if "undecided" in found else "zero"

    for row in rows:
        if row.check != "printed term" or not (row.term.startswith("f_") or row.term.startswith("g_")):
            continue
        if progress:
            progress(f"sympy: {row.term} {row.index}")
        row.symbolic = verdict(check, row)
        termwise[(row.term, row.m)] = row.symbolic
        if row.symbolic != "zero":
            parts = []
            for family in FAMILIES:
                if family not in by_family:
                    by_family[family] = SymbolicCheck(shape, p, states[0],
                                                      without=[f for f in FAMILIES if f != family])
                parts.append(f"{family} {verdict(by_family[family], row)}")
            row.diagnosis.append("sympy, family by family (the others' weights set to 0): " + ", ".join(parts))
    return termwise


def _composite_symbolic(rows, termwise, gaps, shape):
    """G and u: zero if the composition is the chain rule and each input is zero.

    A composition that is not the chain rule, or an input that is not zero,
    gives "nonzero" when the numbers differ (they are the witness), else
    "undecided" (the parts might cancel).
    """
    B = shape.bodies
    f_keys = [("f_i1", None), ("f_i2", None)] + [(name, k) for k in range(B)
                                                 for name in ("f_i(2m+3)", "f_i(2m+4)")]
    g_key = {0: ("g_i0", 0), 1: ("g_i1", 1)}
    for row in rows:
        if row.check != "printed term":
            continue
        if row.term == "G_i1":
            keys, gap_zero = f_keys, gaps.is_zero(0)
        elif row.term == "G_i(m+2)":
            keys, gap_zero = f_keys + [g_key.get(row.m, ("g_im", row.m))], gaps.is_zero(1 + row.m)
        elif row.term == "u_i1":
            keys, gap_zero = [("G_i1", None), ("g_i(n+1)", None)], True
        elif row.term == "u_i(m+2)":
            keys, gap_zero = [("G_i(m+2)", row.m), ("g_i(n+m+2)", row.m)], True
        else:
            continue
        if gap_zero and all(termwise.get(k) == "zero" for k in keys):
            row.symbolic = "zero"
        else:
            row.symbolic = "nonzero" if row.verdict == "mismatch" else "undecided"
        termwise[(row.term, row.m)] = row.symbolic
