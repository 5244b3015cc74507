"""The verdicts as a report: one :class:`Row` per term and index, the :class:`Report`, its conclusion and its text.

At the bottom of the package: every check fills in Rows, and the report reads
only what the rows hold, so it imports none of the checks (and they can all
import it).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

from .. import printed
from ..shape import Shape


@dataclass
class Row:
    """One line of the report: one printed term at one index, or one Ldot check."""

    term: str
    m: int | None
    index: str
    check: str                    # "printed term" or "Theorem 2"
    verdict: str                  # "match" or "mismatch"
    max_abs_error: float
    max_rel_error: float
    samples: int                  # states compared
    mismatching_samples: int = 0
    robots: list = field(default_factory=list)     # 1-based robots where it differs
    transcription: str = "printed"     # or "reconstructed" (lost in the OCR, rebuilt by analogy)
    reading: str | None = None         # how a reconstructed term was read
    diagnosis: list = field(default_factory=list)
    cause: str = ""               # a few words on where a mismatch comes from
    symbolic: str | None = None   # "zero", "nonzero", "undecided" or None (not run)
    loop: str | None = None       # Theorem 2 rows: "exact" or "printed"
    max_ldot: float | None = None
    violations: int | None = None

    def as_dict(self) -> dict:
        return {k: (_finite(v) if isinstance(v, float) else v) for k, v in asdict(self).items()}


def _finite(value):
    """JSON has no inf/nan: they are written as strings."""
    if value is None or math.isfinite(value):
        return value
    return str(value)


@dataclass
class Report:
    shape: Shape
    samples: int
    seed: int
    tolerance: float
    rows: list
    seconds: float
    conclusion: str = ""

    @property
    def mismatches(self) -> list:
        return [r for r in self.rows if r.verdict != "match"]


def _indices(rows) -> str:
    """'m=0..3' for a consecutive run of body indices, else the index texts."""
    ms = [r.m for r in rows]
    if len(rows) > 1 and None not in ms and ms == list(range(ms[0], ms[0] + len(ms))):
        return f" m={ms[0]}..{ms[-1]}"
    texts = [r.index for r in rows if r.index != "-"]
    return (" " + ", ".join(texts)) if texts else ""


def conclusion(report: Report) -> str:
    """One paragraph: what matches, what does not and why, and Theorem 2 along both loops."""
    sh = report.shape
    terms = [r for r in report.rows if r.check == "printed term"]
    bad = [r for r in terms if r.verdict != "match"]
    text = (f"For N={sh.N} robots with n={sh.n} links, q={sh.q} ellipses and z={sh.z} rods "
            f"({report.samples} seeded states, seed {report.seed}, relative tolerance {report.tolerance:g}), "
            f"{len(terms) - len(bad)} of {len(terms)} printed-term checks agree with the exact derivative "
            f"of L and {len(bad)} do not.")
    good = []
    for r in terms:
        if r.verdict == "match" and r.term not in good and not any(b.term == r.term for b in bad):
            good.append(r.term)
    if good:
        text += " Agreeing at every index: " + ", ".join(good) + "."
    if bad:
        # one clause per (term, cause), in the order of the table
        clauses, seen = [], {}
        for r in bad:
            seen.setdefault((r.term, r.cause), []).append(r)
        for (term, cause), group in seen.items():
            label = ("Ldot (" + ", ".join(r.index for r in group) + ")") if term == "Ldot" \
                else term + _indices(group)
            clauses.append(label + (f" [{cause}]" if cause else ""))
        text += " Differing: " + "; ".join(clauses) + "."
    recon = sorted({r.term for r in report.rows if r.transcription != "printed"})
    if recon:
        text += (" (" + ", ".join(recon) + " are partly or wholly lost in the OCR and were "
                 "rebuilt by analogy; their verdicts are about that reading.)")
    for r in report.rows:
        if r.check == "Theorem 2":
            text += (f" Along the {r.loop} closed loop Theorem 2's identity grad L . xdot = "
                     f"-sum(delta v^2 + delta w^2) " + ("holds" if r.verdict == "match" else "fails")
                     + f" (max rel error {r.max_rel_error:.2g} over {r.samples} states on RK4 solutions; "
                     f"largest Ldot {r.max_ldot:.3g}, Ldot > 0 at {r.violations} states).")
    return text


def _table(report: Report, symbolic: bool) -> str:
    header = ["term", "index", "max abs err", "max rel err", "verdict"]
    if symbolic:
        header.append("sympy")
    header.append("note")
    lines = []
    for r in report.rows:
        note = []
        if r.transcription != "printed":
            note.append("reconstructed")
        if r.cause and (r.verdict == "mismatch" or r.check == "Theorem 2"):
            note.append(r.cause)
        cells = [r.term, r.index, f"{r.max_abs_error:.3g}", f"{r.max_rel_error:.3g}", r.verdict]
        if symbolic:
            cells.append(r.symbolic or "-")
        cells.append("; ".join(note))
        lines.append(cells)
    widths = [max(len(str(c)) for c in col) for col in zip(header, *lines)]
    widths[-1] = 0
    fmt = lambda cells: "  ".join(str(c).ljust(w) for c, w in zip(cells, widths)).rstrip()
    out = [fmt(header), fmt(["-" * w for w in widths[:-1]] + ["----"])]
    out += [fmt(cells) for cells in lines]
    return "\n".join(out)


def format_report(report: Report, symbolic: bool = False) -> str:
    sh = report.shape
    parts = [f"mmgen verify: printed equations of Section IV.B vs the exact derivative of L, "
             f"N={sh.N} n={sh.n} q={sh.q} z={sh.z}, {report.samples} states (seed {report.seed})", "",
             _table(report, symbolic), ""]
    notes = [r for r in report.rows if r.diagnosis and (r.verdict == "mismatch" or r.check == "Theorem 2")]
    if notes:
        parts.append("Where they part:")
        # consecutive indices of one term with one cause are told once
        groups = []
        for r in notes:
            if groups and groups[-1][0].term == r.term and groups[-1][0].cause == r.cause \
                    and r.check == "printed term" and r.m is not None and groups[-1][-1].m is not None:
                groups[-1].append(r)
            else:
                groups.append([r])
        for group in groups:
            r = group[0]
            label = (r.term + _indices(group)) if len(group) > 1 else (
                f"{r.term} {r.index}" if r.index != "-" else r.term)
            robots = sorted({k for g in group for k in g.robots})
            counts = sorted({g.mismatching_samples for g in group})
            count = str(counts[0]) if len(counts) == 1 else f"{counts[0]}-{counts[-1]}"
            where = (f"robots {','.join(map(str, robots))}, " if robots else "") + f"{count} of {r.samples} states"
            lines = ([f"differs at {where}"] if r.verdict == "mismatch" else []) + r.diagnosis
            if len(group) > 1:
                lines.append(f"(figures above for {r.index}; the other indices alike)")
            for k, text in enumerate(lines):
                parts.append(f"  {label if k == 0 else ' ' * len(label)}: {text}")
        recon = sorted({r.term for r in report.rows if r.transcription != "printed"})
        for term in recon:
            parts.append(f"  {term}: transcription {printed.RECONSTRUCTED[term]}")
        parts.append("")
    parts.append(report.conclusion)
    parts.append(f"({report.seconds:.1f} s)")
    return "\n".join(parts)
