"""A second set of planted bugs, written by a reviewer who did not write the tests (issue 12, "a set of
planted bugs that is not yours is caught").

    nice -n 10 python tests/mutation/planted_review.py [--only NAME,...] [--json OUT]

Each bug is one realistic slip (a copy-paste index, a dropped term, a rule turned off, a field lost on
load) applied to a shadow copy of the package, one at a time, and run against the test files a user
of the suite would expect to notice it.  test_generated.py is never selected: it fails on any change
to the model's output bytes and so says nothing about behaviour.  A bug is caught when its selection
fails; "passed" means the whole selection passed with the bug in place: a gap in the suite.
"""
from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from mutate import REPO, run_selection, shadow_package  # noqa: E402
from planted import planted  # noqa: E402

MODEL = ["test_oracle.py", "test_derivative.py", "test_embedding.py"]
RULES = ["test_toml_format.py", "test_checks.py"]
RUNS = ["test_simulate.py", "test_integrator_rules.py", "test_result_roundtrip.py"]

# name: (file, old text, new text, selection)
REVIEW_BUGS = {
    "upper wall measured against the workspace width": (
        "codegen/model.py", "eta1 - (r + x_c), eta2 - (r + y_c)]", "eta1 - (r + x_c), eta1 - (r + y_c)]", MODEL),
    "ellipse grown on the A axis twice": (
        "codegen/model.py", "return 1 / (A + r) ** 2, 1 / (B + r) ** 2", "return 1 / (A + r) ** 2, 1 / (A + r) ** 2",
        MODEL),
    "rod closest point y from the rod's x direction": (
        "codegen/model.py", "return a1 + lam * da, b1 + lam * db", "return a1 + lam * da, b1 + lam * da", MODEL),
    "gripper clearance added to link 1": (
        "codegen/model.py", "r.append(0.5 * link_length[k] + (e3 if k == n else 0))",
        "r.append(0.5 * link_length[k] + (e3 if k == 1 else 0))", MODEL),
    "y velocity row with the wrong sign": (
        "codegen/model.py", "row_y = [sin_s[0]] + [b[m] for m in range(n + 1)]",
        "row_y = [sin_s[0]] + [-b[m] for m in range(n + 1)]", MODEL + ["test_simulate.py"]),
    "speed barrier on the limit instead of its square": (
        "codegen/model.py", "return [0.5 * lim ** 2 - e for lim, e in zip(limits, kinetic)]",
        "return [0.5 * lim - e for lim, e in zip(limits, kinetic)]", MODEL),
    "limit floor dropped from L": (
        "codegen/model.py", "(attraction + limit_floor) * limit_barrier", "attraction * limit_barrier", MODEL),
    "partner pair barrier added to the robot itself": (
        "codegen/model.py", "barrier[j] = barrier[j] + sc.phi(j, i, u, m) / MO",
        "barrier[i] = barrier[i] + sc.phi(j, i, u, m) / MO", MODEL),
    "damping of the controller on the wrong speed": (
        "codegen/kernels.py", "u = [-(delta[c] * nu[c] + G[c]) / g[c] for c in range(n + 2)]",
        "u = [-(delta[c] * nu[0] + G[c]) / g[c] for c in range(n + 2)]", MODEL + ["test_simulate.py"]),
    "ellipse start rule skipped": (
        "runtime/scenario/checks.py", "            for l, value in enumerate(values[\"ellipse\"][i][m]):\n                if value <= 0:",
        "            for l, value in enumerate(values[\"ellipse\"][i][m]):\n                if value < -1e300:", RULES),
    "w_0 limit in the message without l_0": (
        "runtime/scenario/checks.py", "w0_max = robot.vmax * np.tan(robot.phi_max) / robot.link_length[0]",
        "w0_max = robot.vmax * np.tan(robot.phi_max)", RULES),
    "final error lost on load": (
        "runtime/result/files.py",
        "fields[key.owner][key.field] = _CODECS[key.kind][1](data[key.name]) if present else None",
        "fields[key.owner][key.field] = _CODECS[key.kind][1](data[key.name.replace(\"final_error\", "
        "\"arrival_time\")]) if present else None", RUNS),
    "Lyapunov rise accepted in C": (
        "templates/integrator.c.j2", "    return lb - la <= rtol * (sa > sb ? sa : sb);",
        "    return lb - la <= rtol * (sa > sb ? sa : sb) || 1;", RUNS),
    "joint sign-crossing rule off in the scipy path": (
        "runtime/run/integration.py", "            if (a[j] > 0.0) != (b[j] > 0.0):\n                return",
        "            if False:\n                return", RUNS),
    # second batch: what a run, a campaign and a tuning search report
    "closest approach of the robot farthest away": (
        "runtime/result/account.py", "            i = int(np.argmin(column))\n            k = int(self.clearance_minimum_index[i, c])",
        "            i = int(np.argmax(column))\n            k = int(self.clearance_minimum_index[i, c])",
        RUNS + ["test_simulate.py"]),
    "peak control is the smallest one": (
        "runtime/result/account.py", "k = robot * ns + int(np.argmax(self.control_peak[",
        "k = robot * ns + int(np.argmin(self.control_peak[", RUNS),
    "rods numbered from 0 in messages": (
        "runtime/base/names.py", 'text = f"robot {i + 1} {body_name(shape, i, idx[1])} against rod {idx[2] + 1}"',
        'text = f"robot {i + 1} {body_name(shape, i, idx[1])} against rod {idx[2]}"', RUNS + RULES),
    "Wilson centre without the halved z^2": (
        "runtime/campaign/report.py", "centre = (p + z * z / (2 * total)) / denominator",
        "centre = (p + z * z / total) / denominator", ["test_campaign.py"]),
    "fleet cost forgets the failures": (
        "runtime/tuning/objective.py",
        "    return failures + float(np.mean([run_cost(o, reference) for o in outcomes])) / WORST",
        "    return float(np.mean([run_cost(o, reference) for o in outcomes])) / WORST", ["test_tuning.py"]),
    "ellipse rotation written in degrees": (
        "runtime/scenario/toml_writer.py", 'f"rotation = {_toml_value(psi)}"]',
        'f"rotation = {_toml_value(psi * 180 / 3.141592653589793)}"]', RULES + ["test_result_roundtrip.py"]),
    "arrival radius compared with a squared distance": (
        "templates/integrator_accounting.c.j2", "int r, now = dx * dx + dy * dy < radius * radius;",
        "int r, now = dx * dx + dy * dy < radius;", RUNS),
    "Lyapunov rule off at the step's end in the scipy path": (
        "runtime/run/scipy_stretch.py",
        "if reason is None and not L_new - l_prev <= lyapunov_rtol * max(s_prev, scale_new):",
        "if False and not L_new - l_prev <= lyapunov_rtol * max(s_prev, scale_new):", RUNS),
    "printed rod term of f_i(2m+4) with q_k1": (
        "codegen/printed.py",
        "return -w * ((y_im - r.d) * (1 - (r.b2 - r.b1) * r.q2)) + w * ((x_im - r.c) * (1 - (r.a2 - r.a1) * r.q2))",
        "return -w * ((y_im - r.d) * (1 - (r.b2 - r.b1) * r.q1)) + w * ((x_im - r.c) * (1 - (r.a2 - r.a1) * r.q2))",
        ["test_verify.py", "test_printed_terms.py"]),
    "verify calls a term a match when exactly one sample is off": (
        "codegen/verify/terms.py", 'return Row(term, m, index, check, "mismatch" if bad.any() else "match",',
        'return Row(term, m, index, check, "mismatch" if bad.sum() > 1 else "match",',
        ["test_verify.py", "test_printed_terms.py"]),
    "every campaign run draws from the first run's seed": (
        "runtime/campaign/axes.py", "np.random.SeedSequence(seed, spawn_key=(index,)).spawn(2)",
        "np.random.SeedSequence(seed, spawn_key=(0,)).spawn(2)", ["test_campaign.py"]),
}

assert not any("," in name for name in REVIEW_BUGS), "--only splits names on commas"


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", type=lambda s: s.split(","))
    parser.add_argument("--timeout", type=float, default=1200)
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    names = args.only or list(REVIEW_BUGS)
    records = []
    with tempfile.TemporaryDirectory(prefix="mmgen-review-") as scratch_name:
        scratch = Path(scratch_name)
        pkg = shadow_package(scratch)
        # a selection that fails on the clean code would "catch" every bug: run each once unmutated
        for selection in {tuple(REVIEW_BUGS[name][3]) for name in names}:
            status, seconds, failed = run_selection(pkg, REPO / "tests", list(selection), args.timeout, scratch)
            if status != "survived":
                print(f"the clean code fails {list(selection)} ({status}: {failed}); nothing measured")
                return 2
            print(f"clean: {', '.join(selection)} pass ({seconds:.0f} s)", flush=True)
        for name in names:
            relative, old, new, selection = REVIEW_BUGS[name]
            with planted(pkg, relative, old, new) as count:
                if count != 1:
                    print(f"{name}: the text to replace occurs {count} times in {relative}; skipped", flush=True)
                    records.append({"bug": name, "file": relative, "verdict": "not applied"})
                    continue
                status, seconds, failed = run_selection(pkg, REPO / "tests", selection, args.timeout, scratch)
            verdict = "caught" if status == "killed" else status
            records.append({"bug": name, "file": relative, "verdict": verdict, "seconds": round(seconds, 1),
                            "first_failure": failed})
            print(f"{name} [{relative}]: {verdict} ({seconds:.0f} s{', ' + str(failed) if failed else ''})",
                  flush=True)
    if args.json:
        args.json.write_text(json.dumps(records, indent=1) + "\n")
    caught = sum(r["verdict"] == "caught" for r in records)
    print(f"caught {caught} of {len(records)}")
    return 0 if caught == len(records) else 1


if __name__ == "__main__":
    sys.exit(main())
