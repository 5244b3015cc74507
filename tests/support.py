"""What the tests share: the repository, the command run as a user runs it, numbers compared, and
commands started as a terminal starts them, waited on by what they do, never by the clock.

A test that interrupts a command must know the command reached the point
it means to interrupt: a line it printed, its progress bar moving, a file
it wrote.  A sleep only guesses, and on a loaded machine guesses wrong.

``HANG_GUARD`` bounds every wait so that a broken product fails the test
instead of hanging the suite; it is never the thing a test asserts.
"""
from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import signal
import struct
import subprocess
import sys
import tempfile
import termios
import time
from pathlib import Path

import math
import textwrap

import numpy as np
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import mmgen
import oracle
from mmgen.layout import avoidance_layout, parameter_layout

HANG_GUARD = 600.0
REPO = Path(__file__).resolve().parent.parent


def field_values(scenario, name: str) -> np.ndarray:
    """The values of parameter field ``name`` in the scenario's p, flat."""
    return np.asarray(scenario.parameters, float)[parameter_layout(scenario.shape)[name].slice()]


def relative(a, b) -> float:
    """|a - b| / |b| (2-norms; b = 0 counts as the smallest positive double)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def central_differences(f, x, relative_step=1e-6) -> np.ndarray:
    """(f(x + h e_k) - f(x - h e_k)) / 2h for every k, h = relative_step * max(1, |x_k|): the
    derivative of a scalar f (a vector) or of a vector f (its columns), by nothing but f."""
    x = np.asarray(x, dtype=float)
    columns = []
    for k in range(x.size):
        h = relative_step * max(1.0, abs(x[k]))
        up, down = x.copy(), x.copy()
        up[k] += h
        down[k] -= h
        columns.append((np.asarray(f(up), float) - np.asarray(f(down), float)) / (2 * h))
    return np.stack(columns, axis=-1)


def mmgen_command(*args) -> list:
    script = Path(sys.executable).parent / "mmgen"
    command = [str(script)] if script.exists() else [sys.executable, "-m", "mmgen.runtime.commands"]
    return command + [str(a) for a in args]


def sigint_as_in_a_terminal() -> None:
    """preexec_fn: SIGINT at its default, as in a terminal's foreground job.

    A process started in the background of a non-interactive shell (a CI
    script's ``pytest &``) has SIGINT ignored, and its children inherit that:
    without this reset a Ctrl-C sent by the test would never arrive.
    """
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def sigint_ignored() -> None:
    """preexec_fn: SIGINT ignored, as a shell starts ``command &`` in a script."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def start(command, *, preexec_fn=sigint_as_in_a_terminal, **kwargs) -> subprocess.Popen:
    """Popen with SIGINT really deliverable (see :func:`sigint_as_in_a_terminal`)."""
    return subprocess.Popen(command, preexec_fn=preexec_fn, **kwargs)


def wait_until(predicate, process: subprocess.Popen | None = None, what: str = "the event") -> None:
    """Poll ``predicate()`` until it holds; fail if ``process`` ends first (or at HANG_GUARD)."""
    deadline = time.monotonic() + HANG_GUARD
    while not predicate():
        if process is not None and process.poll() is not None:
            if predicate():
                return
            raise AssertionError(f"the command ended (exit {process.returncode}) before {what}")
        if time.monotonic() > deadline:
            raise AssertionError(f"no {what} after {HANG_GUARD:g} s: the command hangs")
        time.sleep(0.02)


def complete_lines(path: Path) -> int:
    """Lines of ``path`` that end in a newline (a line being appended is not one yet)."""
    try:
        return path.read_bytes().count(b"\n")
    except FileNotFoundError:
        return 0


def signal_ignored(pid: int, signum: int) -> bool:
    """Whether process ``pid`` ignores ``signum`` (Linux: the SigIgn mask of /proc/PID/status)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigIgn:"):
            return bool(int(line.split()[1], 16) >> (signum - 1) & 1)
    raise AssertionError(f"no SigIgn line in /proc/{pid}/status")


# The position of mmgen.runtime.base.progress's bar: "...| 12.3/2e+04 [..."
BAR_POSITION = re.compile(r"\| ?([0-9.e+-]+)/[0-9.e+-]+ \[")


class OnTerminal:
    """A command whose stderr is a pseudo-terminal 100 columns wide, read as it runs.

    On a terminal the command draws its progress bar, which is the event the
    tests wait on ("the integrator has taken steps").  stdout goes to a file.
    """

    def __init__(self, command, *, cwd=None, env=None, preexec_fn=sigint_as_in_a_terminal, **kwargs):
        self.controller, terminal = pty.openpty()
        # a pseudo-terminal starts 0 columns wide; give it a real width as a terminal window would
        fcntl.ioctl(terminal, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 100, 0, 0))
        self._stdout = tempfile.TemporaryFile()
        try:
            self.process = start(command, cwd=cwd, env=env, stdin=subprocess.DEVNULL, stdout=self._stdout,
                                 stderr=terminal, preexec_fn=preexec_fn, **kwargs)
        finally:
            os.close(terminal)
        self._seen = b""
        self.closed = False

    @property
    def pid(self) -> int:
        return self.process.pid

    @property
    def text(self) -> str:
        return self._seen.decode("utf-8", "replace").replace("\r\n", "\n")

    def _read(self, timeout: float) -> bool:
        """Read what is there (waiting up to ``timeout``); False once the command closed the terminal."""
        if self.closed:
            return False
        if select.select([self.controller], [], [], timeout)[0]:
            try:
                chunk = os.read(self.controller, 65536)
            except OSError:          # EIO: every holder of the terminal's other end is gone
                chunk = b""
            if not chunk:
                self.closed = True
                os.close(self.controller)
                return False
            self._seen += chunk
        return True

    def read_until(self, predicate, what: str) -> str:
        """Read the terminal until ``predicate(text)`` holds; fail if the command ends first."""
        deadline = time.monotonic() + HANG_GUARD
        while not predicate(self.text):
            if not self._read(1.0):
                raise AssertionError(f"the command ended before {what}: {self.text}")
            if time.monotonic() > deadline:
                raise AssertionError(f"no {what} after {HANG_GUARD:g} s: {self.text}")
        return self.text

    def bar_moved(self, beyond: float = 0.0) -> str:
        """Wait until the progress bar shows a position > ``beyond``: the run has accepted steps up to there."""
        return self.read_until(lambda text: any(float(v) > beyond for v in BAR_POSITION.findall(text)),
                               f"the progress bar passed {beyond:g}")

    def pump(self, timeout: float = 0.0) -> None:
        """Read whatever the command drew (a full terminal would block it)."""
        self._read(timeout)

    def finish(self) -> tuple[int, str, str]:
        """Read to the end; (exit status, what the terminal showed, stdout)."""
        deadline = time.monotonic() + HANG_GUARD
        while self._read(1.0):
            if time.monotonic() > deadline:
                self.process.kill()
                raise AssertionError(f"the command did not end within {HANG_GUARD:g} s: {self.text}")
        status = self.process.wait(timeout=HANG_GUARD)
        self._stdout.seek(0)
        stdout = self._stdout.read().decode("utf-8", "replace")
        self._stdout.close()
        return status, self.text, stdout

    def kill(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        if not self.closed:
            self.closed = True
            os.close(self.controller)


def run_mmgen(*args, cwd=None, timeout=600):
    """Run the installed `mmgen` command as a user would (a subprocess)."""
    env = dict(os.environ)
    return subprocess.run(mmgen_command(*args), cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)


# ------------------------------------------------------------------ scenarios and checks several test files share

def run_settings(**values):
    from mmgen.runtime.scenario import RunSettings

    defaults = dict(end_time=40.0, rtol=1e-6, atol=1e-9, output_interval=0.1, arrival_speed=0.02,
                    min_step=1e-10, max_steps=200000)
    defaults.update(values)
    return RunSettings(**defaults)


def stuck_scenario():
    """One 1-link robot on the axis through an ellipse and its target behind it.

    By symmetry it never leaves the axis, so it stops in front of the ellipse:
    a local minimum of L.  (The rod lies on the axis behind the start, keeping the symmetry.)
    """
    from mmgen.runtime.scenario import Scenario

    shape = mmgen.Shape(1, 1, 1, 1)
    layout = parameter_layout(shape)
    p = np.zeros(layout.size)
    values = {"eta": [20, 10], "link_length": [0.8, 0.5], "platform_width": 0.5, "clearance": [0.05, 0.05, 0.05],
              "vmax": 1.0, "phi_max": 0.7, "wmax": [1.0], "target": [17, 5], "ellipse": [10, 5, 1.5, 1.5, 0],
              "rod": [1, 5, 2, 5], "sigma": 0.05, "phi": 0.05,
              "alpha": 0.05, "gamma": 1.0, "beta": 0.05, "xi": 0.05, "delta": 1.5}
    for name, value in values.items():
        f = layout[name]
        p[f.offset:f.offset + f.size] = value
    x0 = np.array([4.0, 5.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    return Scenario(name="stuck", description="symmetric trap", shape=shape, parameters=p, initial_state=x0,
                    target_radius=np.array([0.2]), settings=run_settings(end_time=80.0))


def write_toml(scenario, path):
    from mmgen.runtime.scenario import scenario_to_toml

    path.write_text(scenario_to_toml(scenario))
    return path


def account_by_brute_force(result, solver, spacing=1e-3, fine=1e-5, halo=1.5e-3):
    """What the account should say, by evaluating the saved solution (result.solution()) with the compiled
    model on a grid of ``spacing`` over the run, then on a ``fine`` grid within ``halo`` of each coarse
    extremum (a control spike narrower than the grid would otherwise be cut): per family the minimum and
    its avoidance index; per robot the peak |u|, |speed| and |xdot_i|."""
    shape = result.scenario.shape
    p = np.asarray(result.scenario.parameters, float)
    families = [f for f in avoidance_layout(shape) if f.size]
    # each robot's block, from its own link count (a mixed fleet's blocks differ): the state
    # (x, y, th_0..th_n, v, w_0..w_n) then the controls (n + 2)
    sizes = [2 * n + 5 for n in shape.link_counts]
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    control_starts = np.concatenate([[0], np.cumsum([n + 2 for n in shape.link_counts])[:-1]])
    solution = result.solution()
    t0, t1 = result.steps["t"][0], result.steps["t"][-1]

    def quantities(times):
        """(values to minimise: family minima, -peaks per robot; the avoidance index of each family minimum)."""
        values, where = [], []
        for x in solution(times):
            out = solver.evaluate(x, p)
            avoidance = np.asarray(out["avoidance"])
            k = [f.offset + int(np.argmin(avoidance[f.offset:f.offset + f.size])) for f in families]
            xdot, u = np.asarray(out["xdot"]), np.abs(np.asarray(out["controls"]))
            rates = np.array([np.linalg.norm(xdot[a:a + size]) for a, size in zip(starts, sizes)])
            speeds = np.array([np.abs(x[a + n + 3:a + size]).max()
                               for a, size, n in zip(starts, sizes, shape.link_counts)])
            controls = np.array([u[a:a + n + 2].max() for a, n in zip(control_starts, shape.link_counts)])
            values.append(np.concatenate([avoidance[k], -controls, -speeds, -rates]))
            where.append(k)
        return np.array(values), np.array(where)

    grid = np.append(np.arange(t0, t1, spacing), t1)
    values, where = quantities(grid)
    columns = np.arange(values.shape[1])
    best, best_where = values.min(axis=0), where[np.argmin(values[:, :len(families)], axis=0), range(len(families))]
    for c, k in zip(columns, np.argmin(values, axis=0)):
        fine_values, fine_where = quantities(np.clip(np.arange(grid[k] - halo, grid[k] + halo, fine), t0, t1))
        j = int(np.argmin(fine_values[:, c]))
        if fine_values[j, c] < best[c]:
            best[c] = fine_values[j, c]
            if c < len(families):
                best_where[c] = fine_where[j, c]
    n = len(families)
    return ({f.name: (float(best[c]), int(best_where[c])) for c, f in enumerate(families)},
            -best[n:n + shape.N], -best[n + shape.N:n + 2 * shape.N], -best[n + 2 * shape.N:])


# how far above the true minimum the account may stay: an unsearched dip, EXTREMA_DEPTH times deeper
# than the EXTREMA_GAIN the rule skips
SEARCH_SLACK = 2.0 * 1e-4


def assert_account_matches(account, brute, rel=1e-3):
    families, controls, speeds, rates = brute
    for family, e in account.family_minimum().items():
        value, index = families[family]
        # the account is a minimum over the same solution: above the brute force's by no more than
        # the dips it does not search (shallower than EXTREMA_GAIN of the value, 1e-4) ...
        assert e.value <= value + SEARCH_SLACK * abs(value), (family, e, value)
        # ... and the brute force comes within 1e-3 of it, for the same pair
        assert value - e.value <= rel * abs(e.value), (family, e, value)
        assert index == e.index, (family, e, index)
    for i in range(account.shape.N):
        for peak, sampled in ((account.peak_control(i).value, controls[i]), (account.peak_speed(i).value, speeds[i]),
                              (account.rate_peak[i], rates[i])):
            assert sampled <= peak * (1 + SEARCH_SLACK) and peak - sampled <= rel * peak, (i, peak, sampled)


def one_arm(x0, tol, end_time, target=(14.0, 11.0), alpha=0.05, xi_joint2=0.05):
    """One 2-link robot in an empty 20 x 20 workspace."""
    from mmgen.runtime.scenario import RunSettings, Scenario

    P = oracle.Problem(
        N=1, n=2, eta=(20.0, 20.0), l=np.array([0.8, 0.5, 0.4]), b0=0.5, e=(0.05, 0.07, 0.03),
        vmax=1.0, phimax=0.7, wmax=np.array([1.0, 2.0]), eps=0.0, target=np.array([target]),
        ellipses=np.zeros((0, 5)), rods=np.zeros((0, 4)), alpha=np.full((1, 3, 4), alpha),
        gamma=np.zeros((1, 3, 0)), sigma=np.zeros((1, 3, 0)), phi=np.zeros((1, 1, 3, 3)),
        beta=np.full((1, 4), 0.05), xi=np.array([[xi_joint2, 0.05, 0.05]]), delta=np.full((1, 4), 1.0))
    scenario = Scenario(name="one arm", description="rule test", shape=mmgen.Shape(1, 2, 0, 0),
                        parameters=oracle.pack(P), initial_state=np.array(x0, float), target_radius=np.array([0.2]),
                        settings=RunSettings(end_time=end_time, rtol=tol, atol=tol, output_interval=0.05))
    return P, scenario


def wall_case(tol):
    """Platform backing into the left wall at 0.9 vmax, the target behind the wall, alpha = 1e-6."""
    return one_arm([3.0, 8.0, math.pi, 0.4, 0.6, 0.9, 0.0, 0.0, 0.0], tol, 6.0, target=(-6.0, 8.0), alpha=1e-6)


def small_campaign(seeds=4, extra="", end_time=20.0) -> str:
    return textwrap.dedent(f"""\
        name = "small"
        seed = 7
        [base]
        random = {{ robots = 1, links = 1, ellipses = 1, rods = 0 }}
        [vary]
        seed = {{ range = [0, {seeds}] }}
        limit_floor = [0.0, 0.5]
        [run]
        end_time = {end_time}
        """) + extra


def canonical(rows):
    """Rows without timing, NaN made comparable, sorted by run id."""
    from mmgen.runtime.campaign import untimed

    def clean(value):
        if isinstance(value, float) and math.isnan(value):
            return "nan"
        if isinstance(value, list):
            return [clean(v) for v in value]
        return value
    return sorted(({k: clean(v) for k, v in untimed(r).items()} for r in rows), key=lambda r: r["run_id"])


SMALL = (2, 2, 1, 1)


# A random problem of this shape and seed where robot 2 reaches its target
# and its platform turning rate w_0 then runs into its speed limit U_2 = 0:
# with the paper's exact L the limit barrier fades as F_2 -> 0 (measured:
# plain RK45 accepts a state beyond the limit at t ~ 2.095).
CROSSING = ((2, 3, 1, 1), 0)


def make_scenario(shape_tuple, seed, radius=0.2, **settings):
    """A feasible random problem (mmgen.sampling) as a Scenario."""
    from mmgen.runtime.scenario import Scenario
    from mmgen.sampling import random_problem

    shape = mmgen.Shape(*shape_tuple)
    p, (x0,) = random_problem(shape, seed=seed)
    return Scenario(name=f"random-{shape.name}-seed{seed}", description="random feasible problem",
                    shape=shape, parameters=p, initial_state=x0, target_radius=np.full(shape.N, radius),
                    settings=run_settings(**settings))


def ctrl_c_before(monkeypatch, owner, name):
    """Press Ctrl-C as ``owner.name`` starts (it then runs on)."""
    import signal

    original = getattr(owner, name)

    def pressed(*args, **kwargs):
        signal.raise_signal(signal.SIGINT)
        return original(*args, **kwargs)

    monkeypatch.setattr(owner, name, pressed)


# ------------------------------------------------------------------ hostile values for the APIs that take any object

def assert_one_line(exc: BaseException) -> None:
    """An error a user reads: a message of one line (no traceback of someone else's exception)."""
    message = str(exc)
    assert message and len(message.splitlines()) == 1 and message == message.strip(), repr(message)


def numpy_arrays(shapes=None):
    """Arrays of any dtype numpy has (numbers, bool, complex, dates, strings, bytes, objects) and
    ``shapes`` (default any of up to 4 dimensions), C or Fortran ordered, sliced or read-only."""
    dtypes = st.one_of(hnp.scalar_dtypes(), hnp.byte_string_dtypes(max_len=3), hnp.unicode_string_dtypes(max_len=3),
                       st.sampled_from([np.dtype(object), np.dtype(np.longdouble), np.dtype(">f8"), np.dtype("<i2"),
                                        np.dtype([("a", "f8")])]))
    shapes = shapes if shapes is not None else hnp.array_shapes(min_dims=0, max_dims=4, min_side=0, max_side=4)
    return st.builds(_arranged, hnp.arrays(dtypes, shapes), st.sampled_from(["C", "F", "sliced", "read-only"]))


def _arranged(array: np.ndarray, how: str) -> np.ndarray:
    """The same values in another memory layout: Fortran order, a strided view, or not writable."""
    if how == "F":
        return np.asfortranarray(array)
    if how == "sliced":
        return np.repeat(array, 2, axis=0)[::2] if array.ndim else array
    if how == "read-only":
        array = array.copy()
        array.setflags(write=False)
    return array


def _containers(inner):
    """Lists and tuples (of random depth and length) and dicts of ``inner`` values."""
    return st.one_of(st.lists(inner, max_size=5), st.lists(inner, max_size=3).map(tuple),
                     st.dictionaries(st.text(max_size=3), inner, max_size=2))


def python_values(leaves=st.nothing()):
    """Any Python value a caller might pass: None, numbers of every kind (huge ints, NaN, complex), text,
    bytes, numpy scalars and arrays, ``leaves``, and lists, tuples and dicts of them nested at random."""
    scalars = st.one_of(st.none(), st.booleans(), st.integers(), st.sampled_from([2 ** 64, -(2 ** 200), 10 ** 400]),
                        st.floats(allow_nan=True, allow_infinity=True), st.complex_numbers(), st.text(max_size=8),
                        st.binary(max_size=8), st.floats(width=32).map(np.float32), st.just(Ellipsis))
    return st.recursive(st.one_of(scalars, numpy_arrays(), leaves), _containers, max_leaves=12)
