"""Embedding: the generated C, the example program and its build files, with no Python.

Everything here compiles real C with the system compiler and runs it: the
checked-in paper solver under strict warnings, the Makefile and CMake
builds, the example's closed loop against the Python runtime, sanitizer
runs, and two threads evaluating the solver at once.
"""
from __future__ import annotations

import dataclasses
import os
import shutil
import string
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import mmgen
from mmgen.runtime.scenario.params_file import ExportFormatError, parse_export
from mmgen.sampling import inside_domain

from support import REPO, run_mmgen

SOLVER = "mm_N4_n3_q7_z7"
MACROS = SOLVER.upper()
SOLVER_DIR = REPO / "generated" / SOLVER
EXAMPLES = REPO / "examples"
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Wpedantic", "-Werror"]
SANITIZE = ["-fsanitize=address,undefined", "-fno-omit-frame-pointer", "-g", "-O1"]
SANITIZER_ENV = {"UBSAN_OPTIONS": "halt_on_error=1:print_stacktrace=1",
                 "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0"}
COMPILERS = [pytest.param(name, marks=pytest.mark.skipif(
    shutil.which(name) is None, reason=f"{name} is not installed")) for name in ("gcc", "clang")]


def solver_sources(directory: Path = SOLVER_DIR) -> list[Path]:
    return sorted(directory.glob("*.c"))


def run(command, cwd=None, env=None, timeout=300, check=True) -> subprocess.CompletedProcess:
    environment = dict(os.environ, **(env or {}))
    proc = subprocess.run([str(c) for c in command], cwd=cwd, env=environment,
                          capture_output=True, text=True, timeout=timeout)
    if check and proc.returncode != 0:
        pytest.fail(f"{' '.join(map(str, command))} exited with {proc.returncode}:\n"
                    f"{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}", pytrace=False)
    return proc


def build_example(output: Path, compiler="gcc", flags=(), solver_dir: Path = SOLVER_DIR) -> Path:
    """closed_loop.c and the solver's sources, compiled with strict warnings."""
    name = solver_dir.name
    run([compiler, *STRICT, *flags, f"-I{solver_dir}", f"-DSOLVER={name}",
         f"-DSOLVER_MACROS={name.upper()}", EXAMPLES / "closed_loop.c", *solver_sources(solver_dir),
         "-lm", "-o", output])
    return output


def read_final_state(path: Path) -> tuple[float, np.ndarray]:
    tokens = [t for line in path.read_text().splitlines() for t in line.split("#", 1)[0].split()]
    count = int(tokens[tokens.index("state") + 1])
    start = tokens.index("state") + 2
    return float(tokens[tokens.index("time") + 1]), np.array([float(t) for t in
                                                               tokens[start:start + count]])


def robot_table(stdout: str) -> list[list[str]]:
    """The example's per-robot rows: index, x, y, target x, y, distance, radius, arrived."""
    lines = stdout.splitlines()
    header = next(k for k, line in enumerate(lines) if line.startswith("robot"))
    return [line.split() for line in lines[header + 1:] if line.strip()]


def runtime_disagreement(scenario, t_final, x_final, solver_output) -> float:
    """max_k |x_C - x_runtime| / (atol + rtol |x_runtime|) at the example's end time.

    The runtime (mmgen.runtime.run.simulate, the generated Dormand-Prince
    integrator at the scenario's rtol and atol) integrates to exactly the end
    time of the example, with arrival_speed 0 so that it does not stop early.
    """
    from mmgen.runtime.run.simulate import simulate

    settings = scenario.settings
    same_end = dataclasses.replace(scenario, settings=dataclasses.replace(
        settings, end_time=t_final, arrival_speed=0.0))
    result = simulate(same_end, method="c", solver_output=solver_output)
    # ran to the end time: with arrival_speed 0 nothing arrives; robots inside their disks at the end
    # are "settling" (issue 23), robots elsewhere "end_time"
    assert result.status in ("end_time", "settling"), result.message
    assert result.t[-1] == pytest.approx(t_final, abs=1e-12)
    x_runtime = result.states[-1]
    return float(np.max(np.abs(x_final - x_runtime) / (settings.atol + settings.rtol
                                                       * np.abs(x_runtime))))


# ------------------------------------------------------------------ fixtures

@pytest.fixture(scope="module")
def paper():
    from mmgen.runtime.scenario.paper import paper_scenario

    return paper_scenario()


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("embedding")


@pytest.fixture(scope="module")
def paper_export(workdir) -> Path:
    """The paper scenario, as `mmgen export-params` writes it by default."""
    path = workdir / "paper.txt"
    proc = run_mmgen("export-params", "-o", path)
    assert proc.returncode == 0, proc.stderr
    return path


@pytest.fixture(scope="module")
def example(workdir) -> Path:
    return build_example(workdir / "closed_loop", flags=["-O2"])


@pytest.fixture(scope="module")
def sanitized_example(workdir) -> Path:
    return build_example(workdir / "closed_loop_sanitized", flags=SANITIZE)


@pytest.fixture(scope="module")
def paper_run(example, paper_export, workdir):
    """The example on the paper scenario: (stdout, final time, final state)."""
    proc = run([example, paper_export, workdir / "paper_final.txt"])
    return (proc.stdout, *read_final_state(workdir / "paper_final.txt"))


# ------------------------------------------------------------ export format

def test_export_round_trips_the_paper_scenario_bit_for_bit(paper, paper_export):
    exported = parse_export(paper_export.read_text())
    assert exported.shape == paper.shape.as_tuple()
    assert exported.solver == SOLVER
    assert np.array_equal(exported.parameters, paper.parameters)
    assert np.array_equal(exported.state, paper.initial_state)
    assert np.array_equal(exported.target_radius, paper.target_radius)
    assert exported.end_time == paper.settings.end_time
    assert exported.arrival_speed == paper.settings.arrival_speed


def test_export_reads_a_scenario_file(workdir):
    from mmgen.runtime.scenario import random_scenario, scenario_to_toml

    scenario = random_scenario(mmgen.Shape(2, 2, 1, 1), seed=3)
    toml = workdir / "random.toml"
    toml.write_text(scenario_to_toml(scenario))
    out = workdir / "random.txt"
    proc = run_mmgen("export-params", toml, "-o", out, "--step", "0.005")
    assert proc.returncode == 0, proc.stderr
    exported = parse_export(out.read_text())
    assert exported.shape == (2, 2, 1, 1)
    assert exported.step == 0.005
    assert np.array_equal(exported.parameters, scenario.parameters)
    assert np.array_equal(exported.state, scenario.initial_state)


@pytest.mark.parametrize("args, message", [
    (["missing.toml", "-o", "out.txt"], "does not exist"),
    (["-o", "out.txt", "--step", "0"], "argument --step: expected a positive number, got 0"),
    (["-o", "out.txt", "--end-time", "nan"], "argument --end-time: expected a positive number, got nan"),
    (["-o", "out.txt", "--end-time", "-inf"], "argument --end-time: expected a positive number, got -inf"),
    (["-o", "out.txt", "--arrival-speed", "\u0661"], "argument --arrival-speed: expected a number >= 0, got"),
    (["-o", "out.txt", "--end-time", "0.001", "--step", "0.01"], "longer than the end time"),
    (["-o", "out.txt", "--step", "1e-9"], "the C example counts at most"),
    (["-o", "a-file/out.txt"], "a-file is not a folder"),
    (["-o", "x" * 300 + ".txt"], "bytes long, the file system allows"),
])
def test_export_rejects_bad_input_in_one_line(tmp_path, args, message):
    (tmp_path / "a-file").write_text("")
    proc = run_mmgen("export-params", *args, cwd=tmp_path)
    assert proc.returncode == 2
    assert message in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert "Traceback" not in proc.stderr


def test_export_rejects_an_invalid_scenario_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("this is = = not toml\n")
    proc = run_mmgen("export-params", bad, "-o", tmp_path / "out.txt")
    assert proc.returncode == 2
    assert "bad.toml" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "out.txt").exists()


# ---------------------------------------------------------------- compiling

@pytest.mark.parametrize("compiler", COMPILERS)
def test_generated_solver_and_example_compile_warning_free(compiler, tmp_path):
    # -O2 too: some warnings (uninitialised values) only appear with optimisation.
    for level in ("-O0", "-O2"):
        for source in solver_sources():
            run([compiler, *STRICT, level, "-c", source, "-o", tmp_path / f"{source.stem}.o"])
        run([compiler, *STRICT, level, f"-I{SOLVER_DIR}", "-c", EXAMPLES / "closed_loop.c",
             "-o", tmp_path / "closed_loop.o"])


@pytest.mark.parametrize("compiler", COMPILERS)
@pytest.mark.parametrize("shape", [(1, 1, 0, 0), (2, 2, 1, 1), (3, 1, 0, 2)])
def test_other_shapes_compile_warning_free_with_the_example(compiler, shape, tmp_path):
    """The templates' optional blocks (no obstacles, one robot) stay warning-free too."""
    report = mmgen.generate(*shape, output=tmp_path, compile=False)
    build_example(tmp_path / "closed_loop", compiler=compiler, flags=["-O2"],
                  solver_dir=report.directory)
    name = report.directory.name          # and the sampled-data loop on the held-interval integrator
    run([compiler, *STRICT, "-O2", f"-I{report.directory}", f"-DSOLVER={name}", f"-DSOLVER_MACROS={name.upper()}",
         EXAMPLES / "sampled_loop.c", *solver_sources(report.directory), "-lm", "-o", tmp_path / "sampled_loop"])


# ------------------------------------------------------------- build files

def test_makefile_builds_libraries_and_example(tmp_path, paper_export):
    build = tmp_path / "build"
    run(["make", "-C", EXAMPLES, f"BUILD_DIR={build}", "CFLAGS=" + " ".join([*STRICT, "-O2"])])
    for name in (f"lib{SOLVER}.a", f"lib{SOLVER}.so", "closed_loop", "closed_loop_shared", "sampled_loop"):
        assert (build / name).is_file(), f"make did not produce {name}"
    symbols = run(["nm", "-g", build / f"lib{SOLVER}.so"]).stdout
    assert f"{SOLVER}_rhs" in symbols and f"{SOLVER}_evaluate" in symbols
    static = run([build / "closed_loop", paper_export, tmp_path / "static.txt"])
    shared = run([build / "closed_loop_shared", paper_export, tmp_path / "shared.txt"])
    assert static.stdout.replace("closed_loop_shared", "closed_loop") == shared.stdout
    assert (tmp_path / "static.txt").read_text() == (tmp_path / "shared.txt").read_text()
    # `make run` exports the paper scenario with mmgen and runs it.
    script = Path(sys.executable).parent / "mmgen"
    command = str(script) if script.exists() else f"{sys.executable} -m mmgen.runtime.commands"
    proc = run(["make", "-C", EXAMPLES, f"BUILD_DIR={build}", f"MMGEN={command}", "run"])
    assert "status arrived" in proc.stdout
    assert (build / "paper.txt").read_text() == paper_export.read_text()


def test_makefile_builds_another_solver_for_its_own_scenarios_only(tmp_path, paper_export):
    """SOLVER_DIR selects the solver; the example runs that shape's scenario, refuses others."""
    from mmgen.runtime.scenario import random_scenario, save_scenario

    report = mmgen.generate(2, 2, 1, 1, output=tmp_path / "out", compile=False)
    build = tmp_path / "build"
    run(["make", "-C", EXAMPLES, f"SOLVER_DIR={report.directory}", f"BUILD_DIR={build}",
         "CFLAGS=" + " ".join([*STRICT, "-O2"]), str(build / "closed_loop")])
    scenario = random_scenario(mmgen.Shape(2, 2, 1, 1), seed=3)
    save_scenario(scenario, tmp_path / "random.toml")
    proc = run_mmgen("export-params", tmp_path / "random.toml", "-o", tmp_path / "random.txt")
    assert proc.returncode == 0, proc.stderr
    proc = run([build / "closed_loop", tmp_path / "random.txt", tmp_path / "random_final.txt"])
    assert "status arrived" in proc.stdout
    t_final, x_final = read_final_state(tmp_path / "random_final.txt")
    assert runtime_disagreement(scenario, t_final, x_final, tmp_path / "solvers") < 10

    proc = run([build / "closed_loop", paper_export], check=False)
    assert proc.returncode == 1
    assert ("the file is for the shape N=4 n=3 q=7 z=7, but this program was built with the "
            "solver mm_N2_n2_q1_z1 (N=2 n=2 q=1 z=1)") in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1


def test_make_run_finds_the_repositorys_venv_or_says_how_to_name_mmgen(tmp_path):
    """README "Start here": `make -C examples run` in a shell without the venv activated (issue 23, item 2)."""
    repo = tmp_path / "repo"
    shutil.copytree(EXAMPLES, repo / "examples", ignore=shutil.ignore_patterns("build"))
    path = os.pathsep.join(d for d in os.environ["PATH"].split(os.pathsep)
                           if not (Path(d) / "mmgen").exists())        # no mmgen on PATH
    env = dict(os.environ, PATH=path)
    common = ["make", "-C", repo / "examples", f"SOLVER_DIR={SOLVER_DIR}", "run"]
    proc = subprocess.run(common, env=env, capture_output=True, text=True)
    assert proc.returncode != 0
    assert "no mmgen command" in proc.stderr and "MMGEN=/path/to/mmgen" in proc.stderr
    assert "Error 127" not in proc.stderr and not (repo / "examples" / "build" / "paper.txt").exists()
    script = Path(sys.executable).parent / "mmgen"
    (repo / ".venv" / "bin").mkdir(parents=True)
    (repo / ".venv" / "bin" / "mmgen").symlink_to(script)               # the README's venv, not activated
    proc = subprocess.run(common, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "status arrived" in proc.stdout


def test_makefile_names_a_missing_solver(tmp_path):
    proc = run(["make", "-C", EXAMPLES, f"SOLVER_DIR={tmp_path / 'nothing'}",
                f"BUILD_DIR={tmp_path / 'build'}"], check=False)
    assert proc.returncode != 0
    assert "no generated C sources in" in proc.stderr
    assert "mmgen --links 3 --robots 4 --no-compile" in proc.stderr


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is not installed")
def test_cmake_builds_libraries_and_example(tmp_path, paper_export, paper_run):
    build = tmp_path / "cmake"
    run(["cmake", "-S", EXAMPLES, "-B", build, "-DCMAKE_BUILD_TYPE=Release",
         "-DCMAKE_C_FLAGS=-Werror"])
    run(["cmake", "--build", build])
    assert (build / f"lib{SOLVER}.a").is_file() and (build / f"lib{SOLVER}.so").is_file()
    for program in ("closed_loop", "closed_loop_shared"):
        proc = run([build / program, paper_export, tmp_path / f"{program}.txt"])
        assert "status arrived" in proc.stdout
        t_cmake, x_cmake = read_final_state(tmp_path / f"{program}.txt")
        assert t_cmake == paper_run[1]
        np.testing.assert_allclose(x_cmake, paper_run[2], rtol=1e-9, atol=1e-9)


# ---------------------------------------------------------------- the loop

def test_example_reaches_the_paper_targets(paper_run, paper):
    stdout, t_final, x_final = paper_run
    assert f"status arrived at t = {t_final:.6g}" in stdout, stdout
    assert t_final < paper.settings.end_time
    layout = mmgen.layout.parameter_layout(paper.shape)
    targets = paper.parameters[layout["target"].offset:][:2 * paper.shape.N].reshape(-1, 2)
    rows = robot_table(stdout)
    assert len(rows) == paper.shape.N
    size = paper.shape.robot_state_size
    for i, (row, target, radius) in enumerate(zip(rows, targets, paper.target_radius)):
        end_effector = x_final[i * size:i * size + 2]
        distance = np.hypot(*(end_effector - target))
        assert [float(v) for v in row[1:3]] == pytest.approx(end_effector, abs=1e-6)
        assert float(row[5]) == pytest.approx(distance, rel=1e-3)
        assert distance < radius and row[-1] == "yes"
        speeds = x_final[i * size + paper.shape.n + 3:(i + 1) * size]
        assert np.all(np.abs(speeds) < paper.settings.arrival_speed)


def test_example_agrees_with_the_python_runtime(paper_run, paper, workdir):
    """The paper run, C RK4 against the runtime's adaptive integrator at the same end time."""
    from mmgen.runtime.run.simulate import simulate

    _, t_final, x_final = paper_run
    # Within ten times the runtime's own tolerance, component by component.
    worst = runtime_disagreement(paper, t_final, x_final, workdir / "solvers")
    assert worst < 10, f"C and runtime differ by {worst:.3g} x (atol + rtol |x|)"
    # The runtime on its own also arrives, at about the same time.
    full = simulate(paper, method="c", solver_output=workdir / "solvers")
    assert full.status == "arrived", full.message
    assert abs(np.nanmax(full.arrival_time) - t_final) < paper.settings.output_interval


def test_example_stops_when_a_step_leaves_the_domain(example, paper, tmp_path):
    """A step far too long for the paper scenario ends the run with exit status 3."""
    coarse = tmp_path / "coarse.txt"
    proc = run_mmgen("export-params", "-o", coarse, "--step", "0.5")
    assert proc.returncode == 0, proc.stderr
    proc = run([example, coarse, tmp_path / "coarse_final.txt"], check=False)
    assert proc.returncode == 3, proc.stdout + proc.stderr
    assert "status left_domain" in proc.stdout and "use a smaller step" in proc.stdout
    # The state reported is the last one inside the domain, not the rejected trial.
    t_final, x_final = read_final_state(tmp_path / "coarse_final.txt")
    assert t_final < paper.settings.end_time
    assert inside_domain(paper.shape, x_final, paper.parameters)


# ---------------------------------------------------------- bad parameter files

BAD_FILES = {
    "truncated": (lambda text: text[:len(text) // 2], "unexpected end of file"),
    "wrong count": (lambda text: text.replace("\nparameters ", "\nparameters 1", 1), "expects"),
    "unknown keyword": (lambda text: text.replace("\nstate ", "\nvelocity "),
                        "unknown keyword 'velocity'"),
    "missing section": (lambda text: "\n".join(line for line in text.splitlines()
                                                if not line.startswith("step")),
                        "missing section 'step'"),
    "not a number": (lambda text: text.replace("\narrival_speed ", "\narrival_speed fast #", 1),
                     "expected the arrival speed, got 'fast'"),
    "twice": (lambda text: text.replace("\nend_time ", "\nend_time 1\nend_time ", 1),
              "'end_time' appears twice"),
    "other version": (lambda text: text.replace("mmgen-params 1", "mmgen-params 2"),
                      "unsupported format version"),
    "after end": (lambda text: text + "state 1 2\n", "text after 'end': 'state'"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_example_rejects_bad_files_in_one_line(sanitized_example, paper_export, tmp_path, case):
    edit, message = BAD_FILES[case]
    bad = tmp_path / "bad.txt"
    bad.write_text(edit(paper_export.read_text()))
    proc = run([sanitized_example, bad], env=SANITIZER_ENV, check=False)
    assert proc.returncode == 1, proc.stderr
    assert message in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_python_parser_rejects_what_the_c_reader_rejects(paper_export, case):
    edit, _ = BAD_FILES[case]
    with pytest.raises(ExportFormatError):
        parse_export(edit(paper_export.read_text()))


# ---------------------------------------------------------------- sanitizers

PLANTED_BUGS = {
    "heap-use-after-free": "#include <stdlib.h>\nint main(void)\n{\n    int *a = malloc(sizeof *a);\n"
                           "    *a = 1;\n    free(a);\n    return *a;\n}\n",
    "signed integer overflow": "#include <limits.h>\nint main(int argc, char **argv)\n{\n"
                               "    int big = INT_MAX - 1;\n    (void)argv;\n"
                               "    return big + 2 * argc > 0;\n}\n",
}


@pytest.mark.parametrize("report", sorted(PLANTED_BUGS))
def test_sanitizers_catch_a_planted_bug(tmp_path, report):
    """The sanitizer build and settings work here: each planted bug is reported and fails."""
    source = tmp_path / "planted.c"
    source.write_text(PLANTED_BUGS[report])
    run(["gcc", *SANITIZE, source, "-o", tmp_path / "planted"])
    proc = run([tmp_path / "planted"], env=SANITIZER_ENV, check=False)
    assert proc.returncode != 0 and report in proc.stderr, proc.stderr


def test_example_is_clean_under_address_and_undefined_sanitizers(sanitized_example, paper_export,
                                                                   paper_run, tmp_path):
    proc = run([sanitized_example, paper_export, tmp_path / "sanitized.txt"], env=SANITIZER_ENV)
    assert "runtime error" not in proc.stderr and "Sanitizer" not in proc.stderr, proc.stderr
    t_sanitized, x_sanitized = read_final_state(tmp_path / "sanitized.txt")
    assert t_sanitized == paper_run[1]
    np.testing.assert_allclose(x_sanitized, paper_run[2], rtol=1e-9, atol=1e-9)


# ------------------------------------------------------------------ threads

THREADS_C = string.Template(r"""
/* Two threads evaluate different states with the same solver at once and
 * compare every output bit for bit with the single-threaded results. */
#define _POSIX_C_SOURCE 200112L
#include <pthread.h>
#include <stdio.h>
#include <string.h>

#include "$prefix.h"

enum { STATES = $states, ITERATIONS = $iterations,
       OUT = 2 * ${P}_STATE_SIZE + ${P}_CONTROL_SIZE + ${P}_TERMS_SIZE + 1 + ${P}_AVOIDANCE_SIZE };

static int evaluate(const double *x, const double *p, double *out, double *work)
{
    double *xdot = out, *gradient = xdot + ${P}_STATE_SIZE, *controls = gradient + ${P}_STATE_SIZE;
    double *terms = controls + ${P}_CONTROL_SIZE, *lyapunov = terms + ${P}_TERMS_SIZE;
    return ${prefix}_evaluate(x, p, xdot, gradient, controls, terms, lyapunov, lyapunov + 1, work);
}

typedef struct {
    const double *p, *states, *expected;
    const int *expected_outside;
    int first;
    double *work;
    long evaluations, mismatches;
} Job;

static void *worker(void *argument)
{
    Job *job = argument;
    double out[OUT];
    int iteration, s;
    for (iteration = 0; iteration < ITERATIONS; ++iteration) {
        for (s = job->first; s < STATES; s += 2) {
            const int outside = evaluate(job->states + s * ${P}_STATE_SIZE, job->p, out, job->work);
            job->mismatches += outside != job->expected_outside[s]
                               || memcmp(out, job->expected + s * OUT, sizeof out) != 0;
            job->evaluations++;
        }
    }
    return NULL;
}

int main(int argc, char **argv)
{
    static double p[${P}_PARAM_SIZE], states[STATES * ${P}_STATE_SIZE], expected[STATES * OUT];
    static double work[2][${P}_WORK_SIZE];
    int expected_outside[STATES];
    pthread_t threads[2];
    Job jobs[2];
    FILE *file;
    int k, t;
    if (argc != 2 || !(file = fopen(argv[1], "r"))) {
        fprintf(stderr, "usage: threads DATA\n");
        return 2;
    }
    for (k = 0; k < ${P}_PARAM_SIZE; ++k) {
        if (fscanf(file, "%lf", p + k) != 1) return 2;
    }
    for (k = 0; k < STATES * ${P}_STATE_SIZE; ++k) {
        if (fscanf(file, "%lf", states + k) != 1) return 2;
    }
    fclose(file);
    for (k = 0; k < STATES; ++k) {
        expected_outside[k] = evaluate(states + k * ${P}_STATE_SIZE, p, expected + k * OUT, work[0]);
    }
    for (t = 0; t < 2; ++t) {
        jobs[t].p = p;
        jobs[t].states = states;
        jobs[t].expected = expected;
        jobs[t].expected_outside = expected_outside;
        jobs[t].first = t;
#ifdef SHARE_WORK
        jobs[t].work = work[0];   /* the mistake the test must be able to see */
#else
        jobs[t].work = work[t];
#endif
        jobs[t].evaluations = jobs[t].mismatches = 0;
        if (pthread_create(threads + t, NULL, worker, jobs + t) != 0) return 2;
    }
    for (t = 0; t < 2; ++t) {
        pthread_join(threads[t], NULL);
    }
    for (t = 0; t < 2; ++t) {
        printf("thread %d: %ld evaluations, %ld mismatches\n", t, jobs[t].evaluations,
               jobs[t].mismatches);
    }
    return jobs[0].mismatches + jobs[1].mismatches != 0;
}
""")


@pytest.fixture(scope="module")
def threads_program(workdir):
    """The two-thread program and its data: a random problem of the paper's shape."""
    from mmgen.sampling import random_problem

    states = 8
    p, xs = random_problem(mmgen.Shape(4, 3, 7, 7), seed=11, states=states)
    data = workdir / "threads_data.txt"
    data.write_text("\n".join("%.17g" % v for v in np.concatenate([p, *xs])) + "\n")
    source = workdir / "threads.c"
    source.write_text(THREADS_C.substitute(prefix=SOLVER, P=MACROS, states=states,
                                           iterations=400))
    return source, data


def compile_threads(source: Path, output: Path, flags=()) -> Path:
    run(["gcc", *STRICT, "-pthread", *flags, f"-I{SOLVER_DIR}", source, *solver_sources(), "-lm",
         "-o", output])
    return output


def test_two_threads_get_the_single_threaded_results_bit_for_bit(threads_program, tmp_path):
    source, data = threads_program
    program = compile_threads(source, tmp_path / "threads", ["-O2"])
    proc = run([program, data])
    assert proc.stdout.count("1600 evaluations, 0 mismatches") == 2, proc.stdout


def _thread_sanitizer_works(tmp_path) -> bool:
    probe = tmp_path / "probe.c"
    probe.write_text("int main(void) { return 0; }\n")
    built = subprocess.run(["gcc", "-fsanitize=thread", str(probe), "-o", str(tmp_path / "probe")],
                           capture_output=True)
    return built.returncode == 0 and subprocess.run([str(tmp_path / "probe")]).returncode == 0


def test_thread_sanitizer_finds_no_race_and_sees_a_planted_one(threads_program, tmp_path):
    if not _thread_sanitizer_works(tmp_path):
        pytest.skip("gcc -fsanitize=thread is not available on this machine")
    source, data = threads_program
    clean = compile_threads(source, tmp_path / "threads_tsan", ["-O1", "-g", "-fsanitize=thread"])
    proc = run([clean, data], env={"TSAN_OPTIONS": "halt_on_error=1"})
    assert "ThreadSanitizer" not in proc.stderr, proc.stderr
    # Sharing one work array between the threads is a race: TSan must say so.
    shared = compile_threads(source, tmp_path / "threads_shared", ["-O1", "-g",
                                                                   "-fsanitize=thread",
                                                                   "-DSHARE_WORK"])
    proc = run([shared, data], env={"TSAN_OPTIONS": "halt_on_error=1"}, check=False)
    assert proc.returncode != 0 and "data race" in proc.stderr


# ------------------------------------------------------------------- C++

CXX_COMPILERS = [pytest.param(name, marks=pytest.mark.skipif(
    shutil.which(name) is None, reason=f"{name} is not installed")) for name in ("g++", "clang++")]

CPLUSPLUS = string.Template(r"""
// A C++ translation unit using the generated headers: they must compile as
// C++ (restrict is not a C++ keyword) and link against the C objects.
#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

#include "$prefix.h"
#include "${prefix}_integrator.h"

static_assert(${P}_STATE_SIZE > 0, "sizes are constant expressions in C++ too");

int main()
{
    std::vector<double> x(${P}_STATE_SIZE, 0.0), p(${P}_PARAM_SIZE, NAN), xdot(${P}_STATE_SIZE);
    std::vector<double> work(${P}_WORK_SIZE), integrator_work(${P}_INTEGRATOR_WORK_SIZE);
    const int outside = ${prefix}_rhs(x.data(), p.data(), xdot.data(), work.data());
    std::printf("work_size %ld\ndigest %s\nmacro_digest_matches %d\nnan_outside %d\n",
                ${prefix}_work_size(), ${prefix}_layout_digest(),
                std::strcmp(${prefix}_layout_digest(), ${P}_LAYOUT_DIGEST) == 0, outside > 0);
    return 0;
}
""")


@pytest.mark.parametrize("cxx", CXX_COMPILERS)
def test_headers_compile_as_cplusplus_and_link_with_the_c_objects(cxx, tmp_path):
    cc = {"g++": "gcc", "clang++": "clang"}[cxx]
    if shutil.which(cc) is None:
        pytest.skip(f"{cc} is not installed")
    source = tmp_path / "uses_solver.cpp"
    source.write_text(CPLUSPLUS.substitute(prefix=SOLVER, P=MACROS))
    objects = []
    for c_source in solver_sources():
        objects.append(tmp_path / f"{c_source.stem}.o")
        run([cc, *STRICT, "-O2", "-c", c_source, "-o", objects[-1]])
    program = tmp_path / "uses_solver"
    run([cxx, "-std=c++11", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-O2", f"-I{SOLVER_DIR}",
         source, *objects, "-lm", "-o", program])
    lines = dict(line.split(" ", 1) for line in run([program]).stdout.splitlines())
    module = mmgen.api.load_wrapper(SOLVER_DIR, SOLVER)
    assert int(lines["work_size"]) == module.WORK_SIZE
    assert lines["digest"] == module.LAYOUT_DIGEST
    assert lines["macro_digest_matches"] == "1" and lines["nan_outside"] == "1"
