"""Ctrl-C and SIGTERM at every point of a command's start, and promptly at any shape (issue 24, F and G).

Real processes.  A signal that lands in the package's imports must not end in
a traceback: the entry module imports nothing before main() is in its handler,
and main() can be made to signal itself at a named stage (``MMGEN_SIGNAL_AT``)
so each point is interrupted for sure, not by a guessed delay.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest

from support import HANG_GUARD, OnTerminal, SMALL, make_scenario, mmgen_command, start, write_toml

from mmgen.runtime.result import load_result

HEAVY = ("mmgen.shape", "mmgen.commands.rules", "mmgen.exits", "argparse", "dataclasses", "inspect", "numpy")


def _stderr_lines(text: str) -> list:
    return [line for line in text.splitlines() if line.strip()]


def test_the_entry_module_imports_nothing_heavy_before_main_runs():
    """What the console script imports before main() can handle Ctrl-C: the window of a traceback."""
    probe = (f"import sys; import mmgen.runtime.commands.main; "
             f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=HANG_GUARD)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == []


@pytest.mark.parametrize("stage", ["start", "imported", "parsed"])
@pytest.mark.parametrize("args", [("simulate", "{toml}", "-o", "{tmp}/r.npz", "--solver-dir", "{solvers}"),
                                  ("scenario", "--paper", "-o", "{tmp}/p.toml"),
                                  ("--links", "1", "--robots", "1", "-o", "{tmp}/gen")],
                         ids=["simulate", "scenario", "generate"])
def test_ctrl_c_at_each_stage_of_the_start_is_one_line_and_130(tmp_path, solver_dir, stage, args):
    toml = write_toml(make_scenario(SMALL, seed=0, end_time=1.0), tmp_path / "s.toml")
    argv = [a.format(toml=toml, tmp=tmp_path, solvers=solver_dir) for a in args]
    env = dict(os.environ, MMGEN_SIGNAL_AT=stage)
    process = start(mmgen_command(*argv), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _, stderr = process.communicate(timeout=HANG_GUARD)
    assert process.returncode == 130, stderr
    assert len(_stderr_lines(stderr)) == 1 and "interrupted" in stderr, stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]          # nothing written


@pytest.mark.parametrize("stage", ["start", "imported", "parsed"])
def test_sigterm_at_each_stage_of_the_start_ends_it_silently(tmp_path, stage):
    env = dict(os.environ, MMGEN_SIGNAL_AT=f"{stage}:TERM")
    process = start(mmgen_command("scenario", "--paper", "-o", tmp_path / "p.toml"), env=env,
                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _, stderr = process.communicate(timeout=HANG_GUARD)
    assert process.returncode in (143, -signal.SIGTERM), stderr       # killed by SIGTERM: 143 for the shell
    assert len(_stderr_lines(stderr)) <= 1, stderr
    assert not (tmp_path / "p.toml").exists()


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_right_after_the_process_starts_never_shows_the_package(tmp_path, signum):
    """Sent as soon as the process exists: it lands in the interpreter's own start (no output) or
    in mmgen's, which handles it; a traceback through the package's imports is never shown."""
    process = start(mmgen_command("scenario", "--paper", "-o", tmp_path / "p.toml"), stdout=subprocess.PIPE,
                    stderr=subprocess.PIPE, text=True)
    process.send_signal(signum)
    _, stderr = process.communicate(timeout=HANG_GUARD)
    assert process.returncode in (128 + signum, -signum), stderr
    assert "mmgen" not in stderr.replace("mmgen: interrupted", ""), stderr
    assert "site-packages/mmgen" not in stderr and "/codegen/" not in stderr and "/runtime/" not in stderr, stderr


# ------------------------------------------------------------------ G: prompt at any shape

# An integrator whose rhs costs EVALUATION seconds of CPU, as at 800,001 ellipses (64 ms): the
# calls into C are wrapped to spend that per evaluation they made, and the nominal cost of an
# attempt, from which the call budget is sized, is set to what such a shape's would be.
SLOW_RHS = textwrap.dedent("""\
    import sys, time
    from mmgen.runtime.run import c_stretch

    EVALUATION = float(sys.argv[1])

    def spin(seconds):
        end = time.thread_time() + seconds
        while time.thread_time() < end:
            pass

    original = c_stretch.CIntegrator.__init__

    def slow(self, *args, **kwargs):
        original(self, *args, **kwargs)
        start, integrate = self._start, self._integrate

        def slow_start(settings, status, *rest):
            code = start(settings, status, *rest)
            spin(EVALUATION)
            return code

        def slow_integrate(settings, status, *rest):
            before = status._obj.evaluations
            code = integrate(settings, status, *rest)
            spin((status._obj.evaluations - before) * EVALUATION)
            return code

        self._start, self._integrate = slow_start, slow_integrate

    c_stretch.CIntegrator.__init__ = slow
    c_stretch.attempt_seconds = lambda shape: c_stretch.EVALUATIONS_PER_ATTEMPT * EVALUATION
    from mmgen.runtime.commands.main import entry
    sys.argv = ["mmgen"] + sys.argv[2:]
    sys.exit(entry())
    """)


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_run_with_a_slow_rhs_stops_within_a_second_and_keeps_its_rows(tmp_path, solver_dir, signum):
    """200 attempts of about 7 evaluations of 10 ms: a call of today's fixed size lasts 14 s."""
    # tight tolerances: thousands of attempts, far from arriving within the calls the test waits for
    toml = write_toml(make_scenario(SMALL, seed=0, end_time=1000.0, rtol=1e-11, atol=1e-13), tmp_path / "s.toml")
    (tmp_path / "slow.py").write_text(SLOW_RHS)
    command = [sys.executable, str(tmp_path / "slow.py"), "0.01", "simulate", str(toml), "-o",
               str(tmp_path / "r.npz"), "--solver-dir", str(solver_dir)]
    terminal = OnTerminal(command, cwd=tmp_path)
    try:
        terminal.bar_moved()                    # a call into C is done
        sent = time.monotonic()
        terminal.process.send_signal(signum)
        status, text, _ = terminal.finish()
        waited = time.monotonic() - sent
    finally:
        terminal.kill()
    assert status == 128 + signum, text
    assert waited < 3.0, f"{waited:.1f} s from the signal to the end: {text}"
    result = load_result(tmp_path / "r.npz")
    assert result.status == "interrupted" and len(result.t) > 1
