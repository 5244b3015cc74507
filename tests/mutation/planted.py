"""Realistic bugs planted one at a time (the kinds issue 12 lists), each run against a test selection.

    nice -n 10 python tests/mutation/planted.py [--tests-before DIR] [--only NAME,...]

Each bug is a text replacement in one file of a shadow copy of the package (see mutate.py); a
bug is caught when its selection fails.  With --tests-before, each is also run against the
same selection taken from an older tests/ folder.
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from contextlib import contextmanager
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from mutate import REPO, run_selection, shadow_package, target_path  # noqa: E402

ORACLE = ["test_oracle.py"]
# name: (file, old text, new text, selection)
BUGS = {
    "ellipse across-axis sign": ("codegen/model.py", "across = -dx * sin_psi + dy * cos_psi",
                                 "across = dx * sin_psi + dy * cos_psi", ORACLE + ["test_derivative.py"]),
    "platform radius from e1 twice": ("codegen/model.py", "(platform_width + 2 * e2)", "(platform_width + 2 * e1)",
                                      ORACLE + ["test_derivative.py", "test_plots.py"]),
    "every body centre half a link back": ("codegen/model.py", "factor = 0.5 if k == m else 1.0", "factor = 0.5",
                                           ORACLE + ["test_derivative.py"]),
    "rod lambda not saturated": ("codegen/model.py", "return ops.clip01((x_c - a1) * q1 + (y_c - b1) * q2)",
                                 "return (x_c - a1) * q1 + (y_c - b1) * q2", ORACLE + ["test_derivative.py"]),
    "partner pair weight indexed as the robot's own": (
        "codegen/model.py", "barrier[j] = barrier[j] + sc.phi(j, i, u, m) / MO",
        "barrier[j] = barrier[j] + sc.phi(i, j, m, u) / MO", ORACLE + ["test_derivative.py"]),
    "w_0 limit without l_0": ("codegen/model.py", "w0_max = vmax * ops.tan(phi_max) / l0",
                              "w0_max = vmax * ops.tan(phi_max)", ORACLE + ["test_derivative.py"]),
    # the robot kernel's L is model.robot_lyapunov, shared with the whole-problem L
    "eps doubled in the robot kernel": ("codegen/model.py", "(attraction + limit_floor) * limit_barrier",
                                        "(attraction + 2 * limit_floor) * limit_barrier",
                                        ORACLE + ["test_derivative.py"]),
    "a field inserted into the parameter layout": (
        "codegen/layout.py",
        'Field("beta", (("robot", N), ("r", n + 2)), "speed-limit weights beta_ir, r = 1..n+2"),',
        'Field("beta", (("robot", N), ("r", n + 2)), "speed-limit weights beta_ir, r = 1..n+2"),'
        '\n        Field("spare", (), "planted"),', ORACLE + ["test_derivative.py"]),
    "printed f_i(2m+4) ellipse sign repaired": (
        "codegen/printed.py",
        "            - e.gamma / e.EO ** 2 * (across / (e.B + r_m) ** 2) * e.cos_psi)",
        "            + e.gamma / e.EO ** 2 * (across / (e.B + r_m) ** 2) * e.cos_psi)", ["test_verify.py"]),
    "rod start rule skipped": ("runtime/scenario/checks.py", 'if value <= 0:\n                    problems.append(f"{body} starts on rod',
                               'if False:\n                    problems.append(f"{body} starts on rod',
                               ["test_toml_format.py", "test_checks.py"]),
    "link-1 limit rule at n = 3 misnamed": ("runtime/scenario/checks.py", 'what = "straight (th_m = 0)" if k % 2 == 0',
                                            'what = "straight (th_m = 0)" if k % 3 == 0',
                                            ["test_toml_format.py", "test_checks.py"]),
    "saved lyapunov_scale dropped on load": ("runtime/result/files.py",
                                             "lambda a: None if np.all(np.isnan(a)) else a.copy()),",
                                             "lambda a: None),", ["test_simulate.py", "test_result_roundtrip.py"]),
    "joint sign-crossing rule off in C": ("templates/integrator.c.j2",
                                          "if ((from[RS * i + 2 + m] > 0.0) != (to[RS * i + 2 + m] > 0.0)) {",
                                          "if (0) {", ["test_simulate.py", "test_integrator_rules.py"]),
}


@contextmanager
def planted(pkg: Path, relative: str, old: str, new: str):
    """Inside the block ``relative`` of the shadow package has ``old`` replaced by ``new``; yields the number
    of times ``old`` occurs, and plants nothing unless that is exactly once.  The file is restored after."""
    target = target_path(pkg, relative)
    original = target.read_text()
    count = original.count(old)
    if count != 1:
        yield count
        return
    target.write_text(original.replace(old, new))
    try:
        yield count
    finally:
        target.write_text(original)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tests-before", type=Path)
    parser.add_argument("--only", type=lambda s: s.split(","))
    parser.add_argument("--timeout", type=float, default=900)
    args = parser.parse_args(argv)
    names = args.only or list(BUGS)
    with tempfile.TemporaryDirectory(prefix="mmgen-planted-") as scratch_name:
        scratch = Path(scratch_name)
        pkg = shadow_package(scratch)
        for name in names:
            relative, old, new, selection = BUGS[name]
            with planted(pkg, relative, old, new) as count:
                if count != 1:
                    print(f"{name}: the text to replace occurs {count} times in {relative}; skipped")
                    continue
                verdicts = []
                for label, tests in (("before", args.tests_before), ("after", REPO / "tests")):
                    if tests is None:
                        continue
                    chosen = [s for s in selection if (tests / s.split("::")[0]).exists()]
                    status, seconds, failed = run_selection(pkg, tests, chosen, args.timeout, scratch)
                    verdicts.append(f"{label}: {'caught' if status == 'killed' else status} ({seconds:.0f} s"
                                    f"{', ' + str(failed) if failed else ''})")
            print(f"{name} [{relative}]: " + "; ".join(verdicts), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
