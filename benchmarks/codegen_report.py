"""The codegen benchmark's shapes and its report: sizes of a shape, the table, the issue's targets.

Apart from codegen_benchmark.py (the measuring) so that each file has one job; the benchmark
imports it from the folder it runs in.
"""
from __future__ import annotations

import math


# The targets (issue 2, section 9): shape -> (generate + compile seconds,
# compiler memory MiB or None, rhs ratio mmgen/CasADi or None).
TARGETS = {
    (4, 3, 7, 7): (3.0, None, 0.5),
    (16, 5, 20, 20): (10.0, 1024.0, 0.5),
    (64, 3, 20, 20): (10.0, None, None),
}


def unrolled_size(shape) -> int:
    N, n, q, z = shape
    return N * N * n * n + N * n * (q + z)


def interactions(shape) -> int:
    """Kernel calls that couple two things: body-wall, body-obstacle, body-body."""
    N, n, q, z = shape
    B = n + 1
    return N * B * (1 + q + z) + N * (N - 1) // 2 * B * B


def dominates(shape, other) -> bool:
    return all(a >= b for a, b in zip(shape, other))


def shape_text(shape) -> str:
    return "(" + ",".join(map(str, shape)) + ")"


def fmt(value, digits=3, unit=""):
    if value is None:
        return "-"
    if isinstance(value, str):
        return value
    if value == 0:
        return "0" + unit
    magnitude = math.floor(math.log10(abs(value)))
    decimals = max(0, digits - 1 - magnitude)
    return f"{value:.{decimals}f}{unit}"


def table(rows: list) -> str:
    header = ["shape", "impl", "build s", "emit s", "C KiB", "compile s", "cc MiB",
              "gen+cc s", "rhs C ns", "py 1 ns", "py batch ns", "ns/inter", "max rel diff"]
    lines = []
    for row in rows:
        shape = shape_text(row["shape"])
        mm, cas, sym = row["mmgen"], row["casadi"], row["sympy"]
        lines.append([shape, "mmgen", fmt(mm["build_s"]), fmt(mm["emit_s"]),
                      fmt(mm["c_bytes"] / 1024), fmt(mm["compile_s"]), fmt(mm["compile_mib"]),
                      fmt(mm["generate_compile_s"]), fmt(mm["c_ns"]), fmt(mm["py_single_ns"]),
                      fmt(mm["py_batch_ns"]), fmt(mm["c_ns"] / row["interactions"]),
                      "(reference)"])
        cas_cells = [shape, "casadi", fmt(cas.get("build_s")), fmt(cas.get("emit_s")),
                     fmt(cas["c_bytes"] / 1024) if "c_bytes" in cas else "-",
                     fmt(cas.get("compile_s")), fmt(cas.get("compile_mib")),
                     fmt(cas.get("generate_compile_s")), fmt(cas.get("c_ns")), "-", "-",
                     fmt(cas["c_ns"] / row["interactions"]) if "c_ns" in cas else "-",
                     f"{cas['difference']:.1e}" if "difference" in cas else "-"]
        if cas["status"] != "ok":
            # Fill the first empty timing cell with the reason.
            for idx in (5, 8):
                if cas_cells[idx] == "-":
                    cas_cells[idx] = cas["status"]
                    break
        lines.append(cas_cells)
        sym_cells = [shape, "sympy", fmt(sym.get("build_s")), fmt(sym.get("emit_s")), "-", "-",
                     "-", "-", "-", fmt(sym.get("py_single_ns")), "-",
                     "-", f"{sym['difference']:.1e}" if "difference" in sym else "-"]
        if sym["status"] != "ok":
            idx = 2 if "build_s" not in sym else (3 if "emit_s" not in sym else 9)
            sym_cells[idx] = sym["status"]
        lines.append(sym_cells)
    widths = [max(len(header[c]), *(len(line[c]) for line in lines)) for c in range(len(header))]
    out = ["  ".join(h.ljust(w) for h, w in zip(header, widths)),
           "  ".join("-" * w for w in widths)]
    previous = None
    for line in lines:
        if previous is not None and line[0] != previous:
            out.append("")
        previous = line[0]
        out.append("  ".join(cell.ljust(w) for cell, w in zip(line, widths)))
    return "\n".join(out)


def targets(rows: list) -> tuple[str, list]:
    lines, verdicts = [], []
    by_shape = {tuple(row["shape"]): row for row in rows}
    for shape, (seconds, memory, ratio) in TARGETS.items():
        row = by_shape.get(shape)
        if row is None:
            continue
        mm, cas = row["mmgen"], row["casadi"]
        checks = [f"generate+compile {mm['generate_compile_s']:.2f} s (cold CLI "
                  f"{mm['cli_s']:.2f} s) <= {seconds:g} s: "
                  + ("met" if mm["generate_compile_s"] <= seconds else "MISSED")]
        verdicts.append(mm["generate_compile_s"] <= seconds)
        if memory is not None:
            ok = mm["compile_mib"] < memory
            verdicts.append(ok)
            checks.append(f"compiler memory {mm['compile_mib']:.0f} MiB < {memory:g} MiB: "
                          + ("met" if ok else "MISSED"))
        if ratio is not None:
            if "ratio" in cas:
                ok = cas["ratio"] <= ratio
                verdicts.append(ok)
                checks.append(f"rhs {mm['c_ns']:.0f} ns vs CasADi {cas['c_ns']:.0f} ns = "
                              f"{cas['ratio']:.3f}x <= {ratio:g}x: " + ("met" if ok else "MISSED"))
            else:
                checks.append(f"rhs ratio vs CasADi: not measured ({cas['status']})")
        lines.append(f"{shape_text(shape)}: " + "; ".join(checks))
    measured = [r for r in rows if "ratio" in r["casadi"]]
    if measured:
        lines.append("rhs mmgen / CasADi (median of per-round ratios): " + ", ".join(
            f"{shape_text(r['shape'])} {r['casadi']['ratio']:.3f}x" for r in measured))
    # Growth: ns per interaction across the measured shapes.
    if len(rows) > 1:
        per = [(shape_text(r["shape"]), r["mmgen"]["c_ns"] / r["interactions"], r["interactions"])
               for r in rows]
        lines.append("rhs ns per interaction (body-wall + body-obstacle + body-body kernel calls): "
                     + ", ".join(f"{s} {v:.2f} ({k})" for s, v, k in per))
        big = by_shape.get((64, 3, 20, 20))
        if big is not None:
            smaller = [r for r in rows if r is not big and r["interactions"] >= 100]
            if smaller:
                worst = max(r["mmgen"]["c_ns"] / r["interactions"] for r in smaller)
                value = big["mmgen"]["c_ns"] / big["interactions"]
                ok = value <= 1.1 * worst
                verdicts.append(ok)
                lines.append(f"(64,3,20,20): {value:.2f} ns/interaction vs at most {worst:.2f} on "
                             "the smaller shapes (10% noise allowance): "
                             + ("met (linear or better)" if ok else "MISSED (superlinear)"))
    return "\n".join(lines), verdicts
