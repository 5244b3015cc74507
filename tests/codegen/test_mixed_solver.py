"""The generated C of robots with different numbers of links (issue 21, item 2), compiled and run.

The solver against tests/oracle.py, the batch and the plant, a NaN in the padding
of p, the Jacobian against CasADi's of the model's unrolled rhs and central
differences, the Python wrapper against the library called directly, robots
without coupling against their own single-robot solvers, determinism across
processes, the closed-loop integrator against solve_ivp (each robot's extrema
from its own slots), and the held plant with a joint event of one robot.
"""
from __future__ import annotations

import numpy as np
import pytest

import oracle
from support import central_differences, relative

MIXED = [(3, (3, 1, 2), 2, 2), (4, (3, 3, 1, 2), 3, 3)]
# what the generator writes for a solver of the exact controller, uniform or mixed
SOLVER_FILES = (".c", ".h", ".py", "_held.c", "_held.h", "_integrator.c", "_integrator.h", "_jacobian.c",
                "_jacobian.h", "_layout.json")


class MixedLibrary:
    """The compiled solver of a mixed shape called through ctypes directly: a binding independent of the
    generated wrapper, which test_the_python_wrapper_of_a_mixed_solver checks against it."""

    def __init__(self, report):
        import ctypes

        self.prefix = report.config.prefix
        self.lib = ctypes.CDLL(str(report.library))
        size = {name: getattr(self.lib, f"{self.prefix}_{name}_size") for name in
                ("work", "state", "param", "control", "terms", "avoidance")}
        for function in size.values():
            function.restype = ctypes.c_long
        self.size = {name: int(function()) for name, function in size.items()}
        self.work = np.zeros(self.size["work"])

    @staticmethod
    def _ptr(array):
        import ctypes

        return array.ctypes.data_as(ctypes.POINTER(ctypes.c_double))

    def evaluate(self, x, p):
        out = {"xdot": np.full(self.size["state"], np.nan), "gradient": np.full(self.size["state"], np.nan),
               "controls": np.full(self.size["control"], np.nan), "terms": np.full(self.size["terms"], np.nan),
               "lyapunov": np.full(1, np.nan), "avoidance": np.full(self.size["avoidance"], np.nan)}
        x, p = np.ascontiguousarray(x, float), np.ascontiguousarray(p, float)
        outside = getattr(self.lib, f"{self.prefix}_evaluate")(
            self._ptr(x), self._ptr(p), *[self._ptr(out[k]) for k in
                                         ("xdot", "gradient", "controls", "terms", "lyapunov", "avoidance")],
            self._ptr(self.work))
        return outside, out

    def rhs_batch(self, xs, p):
        import ctypes

        xs, p = np.ascontiguousarray(xs, float), np.ascontiguousarray(p, float)
        out = np.full(xs.shape, np.nan)
        function = getattr(self.lib, f"{self.prefix}_rhs_batch")
        outside = function(ctypes.c_size_t(xs.shape[0]), self._ptr(xs), self._ptr(p), self._ptr(out),
                           self._ptr(self.work))
        return outside, out

    def jacobian(self, x, p):
        """(outside, dense d xdot / dx, the library's CSC pattern (colind, row))."""
        import ctypes

        lib, prefix = self.lib, self.prefix
        getattr(lib, f"{prefix}_jacobian_sparsity").restype = ctypes.POINTER(ctypes.c_long)
        getattr(lib, f"{prefix}_jacobian_nnz").restype = ctypes.c_long
        getattr(lib, f"{prefix}_jacobian_work_size").restype = ctypes.c_long
        nnz = getattr(lib, f"{prefix}_jacobian_nnz")()
        pattern = getattr(lib, f"{prefix}_jacobian_sparsity")()
        nrow, ncol = pattern[0], pattern[1]
        colind = [pattern[2 + k] for k in range(ncol + 1)]
        row = [pattern[3 + ncol + k] for k in range(nnz)]
        values = np.full(nnz, np.nan)
        work = np.zeros(getattr(lib, f"{prefix}_jacobian_work_size")())
        x, p = np.ascontiguousarray(x, float), np.ascontiguousarray(p, float)
        outside = getattr(lib, f"{prefix}_jacobian")(self._ptr(x), self._ptr(p), self._ptr(values), self._ptr(work))
        dense = np.zeros((nrow, ncol))
        for c in range(ncol):
            dense[row[colind[c]:colind[c + 1]], c] = values[colind[c]:colind[c + 1]]
        return outside, dense, (colind, row)

    def plant_rhs(self, x, u, p):
        x, u, p = (np.ascontiguousarray(a, float) for a in (x, u, p))
        out = np.full(x.size, np.nan)
        bad = getattr(self.lib, f"{self.prefix}_plant_rhs")(self._ptr(x), self._ptr(u), self._ptr(p), self._ptr(out))
        return bad, out


@pytest.fixture(scope="module")
def mixed_libraries(tmp_path_factory):
    import mmgen

    folder = tmp_path_factory.mktemp("mixed")
    return {shape: MixedLibrary(mmgen.generate(*shape, output=folder)) for shape in MIXED}


def test_the_mixed_solver_is_generated_deterministically_and_compiles_warning_free(tmp_path):
    import subprocess

    from mmgen.build import find_compiler
    from mmgen.emit import CodegenConfig, render
    from mmgen.shape import Shape

    config = CodegenConfig(Shape(4, (3, 3, 1, 2), 7, 7))
    files = render(config).files
    assert files == render(config).files
    assert sorted(files) == sorted(f"mm_N4_n3_3_1_2_q7_z7{suffix}" for suffix in SOLVER_FILES)
    source = files["mm_N4_n3_3_1_2_q7_z7.c"]
    # one robot kernel per distinct link count, the body kernels once
    for name in ("radii", "robot_kinematics", "robot_closure", "robot_plant"):
        assert [f"static void k_{name}_n{k}(" in source for k in (1, 2, 3)] == [True] * 3
        assert f"static void k_{name}(" not in source
    assert source.count("static void k_body_pair(") == 1
    for name, text in files.items():
        (tmp_path / name).write_text(text)
    for source in sorted(name for name in files if name.endswith(".c")):
        proc = subprocess.run([find_compiler(), "-std=c99", "-O2", "-Wall", "-Wextra", "-Wpedantic", "-Werror", "-c",
                               source, "-o", source + ".o"], cwd=tmp_path, capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr


def test_the_header_says_where_each_robot_starts():
    from mmgen.emit import CodegenConfig, render
    from mmgen.shape import Shape

    files = render(CodegenConfig(Shape(4, (3, 3, 1, 2), 7, 7))).files
    header = files["mm_N4_n3_3_1_2_q7_z7.h"]
    for i, (links, start, control) in enumerate(zip((3, 3, 1, 2), (0, 11, 22, 29), (0, 5, 10, 13))):
        assert f"#define MM_N4_N3_3_1_2_Q7_Z7_ROBOT{i}_LINKS {links}\n" in header
        assert f"#define MM_N4_N3_3_1_2_Q7_Z7_ROBOT{i}_STATE_START {start}\n" in header
        assert f"#define MM_N4_N3_3_1_2_Q7_Z7_ROBOT{i}_CONTROL_START {control}\n" in header
    assert "#define MM_N4_N3_3_1_2_Q7_Z7_STATE_SIZE 38\n" in header
    assert "#define MM_N4_N3_3_1_2_Q7_Z7_CONTROL_SIZE 17\n" in header
    import json

    layout = json.loads(files["mm_N4_n3_3_1_2_q7_z7_layout.json"])
    assert layout["shape"]["links"] == [3, 3, 1, 2]
    assert [(b["state_start"], b["state_size"]) for b in layout["state"]] == [(0, 11), (11, 11), (22, 7), (29, 9)]


@pytest.mark.parametrize("shape_tuple", MIXED, ids=lambda s: "N{}_n{}".format(s[0], "-".join(map(str, s[1]))))
def test_the_compiled_mixed_solver_equals_the_oracle(mixed_libraries, shape_tuple):
    """xdot, the gradient, the controls, L and every avoidance value (the padding +inf) at
    random fleets of different robots; each robot's terms past its own bodies are 0."""
    library = mixed_libraries[shape_tuple]
    for seed in (1, 2):
        P, x = oracle.random_problem(shape_tuple, seed=seed)
        p = oracle.pack(P)
        assert library.size["param"] == p.size and library.size["state"] == x.size
        outside, out = library.evaluate(x, p)
        assert outside == 0
        grad = oracle.gradient(P, x)
        u, xdot = oracle.controls_and_xdot(P, x, grad)
        assert relative(out["xdot"], xdot) < 1e-11
        assert relative(out["gradient"], grad) < 1e-12
        assert relative(out["controls"], u) < 1e-11
        assert out["lyapunov"][0] == pytest.approx(oracle.lyapunov(P, x), rel=1e-13)
        avoid = oracle.flat_avoidance(P, x)
        assert np.array_equal(np.isinf(out["avoidance"]), np.isinf(avoid))
        finite = np.isfinite(avoid)
        assert relative(out["avoidance"][finite], avoid[finite]) < 1e-13


def test_the_mixed_batch_and_plant_are_the_single_calls_and_system_1(mixed_libraries):
    shape_tuple = MIXED[1]
    library = mixed_libraries[shape_tuple]
    states, p = [], None
    for seed in range(3):
        P, x = oracle.random_problem(shape_tuple, seed=seed)
        p = oracle.pack(P) if p is None else p
        states.append(x)
    P0 = oracle.unpack((4, (3, 3, 1, 2), 3, 3), p)
    outside, batch = library.rhs_batch(np.array(states), p)
    for k, x in enumerate(states):
        single_outside, single = library.evaluate(x, p)
        assert np.array_equal(batch[k], single["xdot"])
        assert outside >= (single_outside != 0)
    x = states[0]
    u = np.linspace(-1.0, 1.0, library.size["control"])
    bad, xdot = library.plant_rhs(x, u, p)
    assert bad == 0
    start, control = 0, 0
    for i, n in enumerate((3, 3, 1, 2)):
        _, _, theta, v, omega = oracle.robot_state(P0, x, i)
        J = oracle.velocity_map(P0.robot(i), theta)
        assert relative(xdot[start:start + n + 3], J @ np.array([v] + list(omega))) < 1e-14
        assert np.array_equal(xdot[start + n + 3:start + 2 * n + 5], u[control:control + n + 2])
        start, control = start + 2 * n + 5, control + n + 2


@pytest.mark.parametrize("shape_tuple", MIXED, ids=lambda s: "N{}_n{}".format(s[0], "-".join(map(str, s[1]))))
def test_the_mixed_jacobian_against_central_differences_of_the_compiled_rhs(mixed_libraries, shape_tuple):
    """Every entry, and the pattern: per robot blocks (a column of robot j's speeds reaches only
    robot j's rows), the one jacobian.py documents."""
    from mmgen.jacobian import jacobian_sparsity
    from mmgen.shape import Shape

    from mmgen.sampling import random_problem

    library = mixed_libraries[shape_tuple]
    shape = Shape(*shape_tuple)
    # sampling's problems (obstacles a cell away, as test_jacobian.py's): the oracle's, with
    # obstacles at the bodies, have entries of 1e7 where central differences lose 1e-5
    p, (x,) = random_problem(shape, seed=11, fleet=True)
    outside, J, (colind, row) = library.jacobian(x, p)
    assert outside == 0
    assert (colind, row) == tuple(jacobian_sparsity(shape))
    central = central_differences(lambda z: library.evaluate(z, p)[1]["xdot"], x)
    import casadi as ca

    from mmgen.layout import parameter_layout
    from mmgen.reference import full_functions

    xs, ps = ca.SX.sym("x", shape.state_size), ca.SX.sym("p", parameter_layout(shape).size)
    exact = np.array(ca.Function("J", [xs, ps], [ca.jacobian(full_functions(shape)["rhs"](xs, ps), xs)])(x, p))
    scale = np.max(np.abs(exact))
    # the model's unrolled rhs differentiated by CasADi: the same mathematics, to round-off
    assert np.max(np.abs(J - exact)) <= 1e-10 * scale
    # central differences: truncation O(h^2) plus round-off / h, 1e-5 of the largest entry
    assert np.max(np.abs(J - central)) <= 1e-5 * scale
    outside_pattern = np.ones_like(J, dtype=bool)
    for c in range(x.size):
        outside_pattern[row[colind[c]:colind[c + 1]], c] = False
    assert np.all(central[outside_pattern] == 0.0)
    last = shape.robot_state_slice(shape.N - 1)
    assert not J[:last.start, last.start + shape.robot_links(shape.N - 1) + 3:].any()   # its speeds


def test_the_python_wrapper_of_a_mixed_solver(tmp_path, mixed_libraries):
    """mmgen.solver at a mixed shape: its methods give the C's values (called through ctypes
    here directly), its constants the ragged blocks, and a state of the wrong size one line."""
    import mmgen

    shape_tuple = MIXED[1]
    solver = mmgen.solver(*shape_tuple, output=tmp_path)
    module = solver.module
    assert module.SHAPE["links"] == [3, 3, 1, 2] and module.STATE_SIZE == 38 and module.CONTROL_SIZE == 17
    assert module.ROBOT_STATE_STARTS == (0, 11, 22, 29) and module.ROBOT_CONTROL_STARTS == (0, 5, 10, 13)
    assert not hasattr(module, "ROBOT_STATE_SIZE")
    P, x = oracle.random_problem(shape_tuple, seed=6)
    p = oracle.pack(P)
    _, direct = mixed_libraries[shape_tuple].evaluate(x, p)
    assert np.array_equal(solver.rhs(x, p), direct["xdot"])
    assert np.array_equal(solver.rhs(np.array([x, x]), p)[1], direct["xdot"])
    assert np.array_equal(solver.controls(x, p), direct["controls"])
    assert np.array_equal(solver.gradient(x, p), direct["gradient"])
    assert np.array_equal(solver.avoidance(x, p), direct["avoidance"])
    out = np.zeros(38)
    solver.bind(p).rhs(x, out)
    assert np.array_equal(out, direct["xdot"])
    assert np.array_equal(solver.jacobian(x, p), mixed_libraries[shape_tuple].jacobian(x, p)[1])
    with pytest.raises(module.SolverInputError) as info:
        solver.rhs(np.zeros(50), p)
    assert "\n" not in str(info.value) and "(38,)" in str(info.value)


def test_a_nan_in_the_padding_of_p_counts_as_outside(mixed_libraries):
    from mmgen.layout import parameter_layout
    from mmgen.shape import Shape

    shape_tuple = MIXED[1]
    library = mixed_libraries[shape_tuple]
    P, x = oracle.random_problem(shape_tuple, seed=4)
    p = oracle.pack(P)
    assert library.evaluate(x, p)[0] == 0
    padding = parameter_layout(Shape(*shape_tuple))["link_length"].index(2, 3)   # robot 3 has 1 link
    p[padding] = np.nan
    assert library.evaluate(x, p)[0] > 0

def test_compiled_robots_that_do_not_interact_are_each_their_own_single_robot_solver(tmp_path, mixed_libraries):
    """phi = 0: robot i's block of the mixed solver's xdot, gradient and controls is the
    single-robot solver's of its own n_i (compiled from its own uniform shape) to round-off."""
    import mmgen

    shape_tuple = MIXED[0]
    library = mixed_libraries[shape_tuple]
    P, x = oracle.random_problem(shape_tuple, seed=8)
    P = P.with_(phi=np.zeros_like(P.phi))
    _, mixed = library.evaluate(x, oracle.pack(P))
    start, control = 0, 0
    for i, n in enumerate(shape_tuple[1]):
        single = oracle.single_robot(P, i)
        solver = mmgen.solver(1, n, shape_tuple[2], shape_tuple[3], output=tmp_path)
        block, u_block = slice(start, start + 2 * n + 5), slice(control, control + n + 2)
        ps, xs = oracle.pack(single), x[block]
        assert relative(mixed["xdot"][block], solver.rhs(xs, ps)) < 1e-14, f"robot {i + 1}"
        assert relative(mixed["gradient"][block], solver.gradient(xs, ps)) < 1e-14, f"robot {i + 1}"
        assert relative(mixed["controls"][u_block], solver.controls(xs, ps)) < 1e-14, f"robot {i + 1}"
        start, control = block.stop, u_block.stop


def test_a_mixed_solver_does_not_depend_on_the_process(tmp_path, monkeypatch):
    """The same bytes under two hash seeds (the distinct link counts are sorted, not a set's order)."""
    from support import run_mmgen

    files = []
    for seed in ("0", "1"):
        monkeypatch.setenv("PYTHONHASHSEED", seed)
        folder = tmp_path / seed
        folder.mkdir()
        proc = run_mmgen("--links", "2,3,1", "--robots", "3", "-q", "1", "-z", "1", "--no-compile", cwd=folder)
        assert proc.returncode == 0, proc.stderr
        solver = folder / "generated" / "mm_N3_n2_3_1_q1_z1"
        files.append({path.name: path.read_bytes() for path in sorted(solver.iterdir())})
    assert files[0] == files[1] and len(files[0]) == len(SOLVER_FILES)

# ------------------------------------------------------------------ the integrator of a mixed fleet

def _integrator_types(N):
    """Settings, Status, Samples, Extrema as ctypes structures, from mmgen.integrator_interface
    (the description the integrator header renders them from)."""
    import ctypes

    from mmgen.integrator_interface import C_TYPES, STRUCTS

    types = []
    for struct in STRUCTS:
        fields = []
        for f in struct.fields():
            name, pointer = C_TYPES[f.ctype]
            ctype = ctypes.POINTER(getattr(ctypes, name)) if pointer else getattr(ctypes, name)
            fields.append((f.name, ctype * f.count(N) if f.extent else ctype))
        types.append(type(struct.name.capitalize(), (ctypes.Structure,), {"_fields_": fields}))
    return types


def _rows(Samples, capacity, state, controls, families):
    import ctypes

    arrays = {"t": np.empty(capacity), "x": np.empty((capacity, state)), "controls": np.empty((capacity, controls)),
              "lyapunov": np.empty(capacity), "lyapunov_scale": np.empty(capacity),
              "clearance": np.empty((capacity, families))}
    rows = Samples()
    rows.capacity, rows.count = capacity, 0
    for name, array in arrays.items():
        setattr(rows, name, array.ctypes.data_as(ctypes.POINTER(ctypes.c_double)))
    return rows, arrays


def test_the_c_integrator_runs_a_mixed_fleet_as_scipy_integrates_its_rhs(tmp_path):
    """Samples against solve_ivp of the wrapper's rhs; every robot's peak speeds and rate in the
    extrema are its own slots' (a robot read at another's offset shows)."""
    import ctypes

    import mmgen
    from scipy.integrate import solve_ivp

    from mmgen.layout import AVOIDANCE_FAMILIES
    from mmgen.sampling import random_problem

    shape_tuple = (3, (3, 1, 2), 1, 1)
    shape = mmgen.Shape(*shape_tuple)
    solver = mmgen.solver(*shape_tuple, output=tmp_path)
    lib, name = ctypes.CDLL(str(solver.report.library)), solver.report.config.prefix
    Settings, Status, Samples, Extrema = _integrator_types(shape.N)
    p, (x0,) = random_problem(shape, seed=2, fleet=True)
    settings = Settings(end_time=1.0, output_interval=0.25, rtol=1e-10, atol=1e-12, min_step=1e-12,
                        lyapunov_rtol=1e6, arrival_speed=1e-3)
    for i in range(shape.N):
        settings.target_radius[i] = 0.2
    status = Status()
    double_p = ctypes.POINTER(ctypes.c_double)
    work_size = getattr(lib, f"{name}_integrator_work_size")
    work_size.restype = ctypes.c_long
    work = np.zeros(work_size())
    x = np.array(x0)
    start, integrate = getattr(lib, f"{name}_integrator_start"), getattr(lib, f"{name}_integrate")
    start.argtypes = [ctypes.POINTER(Settings), ctypes.POINTER(Status), ctypes.c_double, double_p, double_p, double_p]
    integrate.argtypes = [ctypes.POINTER(Settings), ctypes.POINTER(Status), double_p, double_p, ctypes.c_long,
                          ctypes.POINTER(Samples), ctypes.POINTER(Samples), ctypes.POINTER(Extrema), double_p]
    families, extrema_size = len(AVOIDANCE_FAMILIES), shape.N * len(AVOIDANCE_FAMILIES) + 2 * shape.control_size + shape.N
    samples, sample_rows = _rows(Samples, 64, shape.state_size, shape.control_size, families)
    steps, step_rows = _rows(Samples, 100_000, shape.state_size, shape.control_size, families)   # kept alive
    value, when = np.full(extrema_size, np.inf), np.full(extrema_size, np.nan)
    index = np.full(shape.N * families, -1, dtype=np.int_)
    extrema = Extrema(value.ctypes.data_as(double_p), when.ctypes.data_as(double_p),
                      index.ctypes.data_as(ctypes.POINTER(ctypes.c_long)))

    def ptr(a):
        return a.ctypes.data_as(double_p)
    assert start(ctypes.byref(settings), ctypes.byref(status), 0.0, ptr(x), ptr(p), ptr(work)) == 0
    for _ in range(100):
        code = integrate(ctypes.byref(settings), ctypes.byref(status), ptr(x), ptr(p), 0, ctypes.byref(samples),
                         ctypes.byref(steps), ctypes.byref(extrema), ptr(work))
        if code != 0:
            break
    assert status.t == 1.0 and samples.count == 5, (code, status.t, samples.count)
    t = sample_rows["t"][:5]
    assert np.allclose(t, [0.0, 0.25, 0.5, 0.75, 1.0])
    reference = solve_ivp(lambda _, y: solver.rhs(y, p), (0.0, 1.0), x0, t_eval=t, rtol=1e-12, atol=1e-13,
                          method="DOP853")
    assert np.max(np.abs(sample_rows["x"][:5] - reference.y.T)) < 1e-7
    assert np.array_equal(sample_rows["controls"][2], solver.controls(sample_rows["x"][2], p))
    # extrema: robot i's peak |v|, |w_0..w_n| at X_SPEED + control_start[i], its |xdot_i| at X_RATE + i,
    # each the largest over the step rows (which hold the located extrema) of its own slots
    x_speed = shape.N * families + shape.control_size
    x_rate = x_speed + shape.control_size
    rows = step_rows["x"][:steps.count]
    for i in range(shape.N):
        n, block = shape.robot_links(i), shape.robot_state_slice(i)
        speeds = np.abs(rows[:, block.start + n + 3:block.stop]).max(axis=0)
        peak = -value[x_speed + shape.robot_control_starts[i]:x_speed + shape.robot_control_starts[i] + n + 2]
        assert relative(peak, speeds) < 1e-12, f"robot {i + 1}"
        rates = max(np.linalg.norm(solver.rhs(row, p)[block]) for row in rows)
        assert -value[x_rate + i] == pytest.approx(rates, rel=1e-6), f"robot {i + 1}"


def test_the_held_interval_of_a_mixed_fleet(tmp_path):
    """The plant with u held, against solve_ivp of the wrapper's plant_rhs; and a joint of the
    2-link robot driven through th_2 = 0 is the event, named by its own joint slot."""
    import ctypes

    import mmgen
    from scipy.integrate import solve_ivp

    from mmgen.layout import avoidance_layout
    from mmgen.sampling import random_problem

    shape_tuple = (3, (3, 1, 2), 1, 1)
    shape = mmgen.Shape(*shape_tuple)
    solver = mmgen.solver(*shape_tuple, output=tmp_path)
    lib, name = ctypes.CDLL(str(solver.report.library)), solver.report.config.prefix
    held = getattr(lib, f"{name}_held_interval")
    double_p, long_p = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_long)
    held.argtypes = [double_p, ctypes.c_double, double_p, double_p, double_p, ctypes.c_double, ctypes.c_double,
                     double_p, ctypes.c_long, long_p, double_p, double_p, double_p, long_p, long_p, double_p]
    size = getattr(lib, f"{name}_held_work_size")
    size.restype = ctypes.c_long
    work = np.zeros(size())
    p, (x0,) = random_problem(shape, seed=4, fleet=True)
    u = np.linspace(-0.2, 0.2, shape.control_size)

    def run(x, t_end):
        t, h = ctypes.c_double(0.0), ctypes.c_double(0.0)
        count, event = ctypes.c_long(0), ctypes.c_long(-1)
        counters = np.zeros(4, dtype=np.int_)
        x = np.array(x)
        code = held(ctypes.byref(t), t_end, x.ctypes.data_as(double_p), u.ctypes.data_as(double_p),
                    p.ctypes.data_as(double_p), 1e-11, 1e-13, ctypes.byref(h), 0, ctypes.byref(count), None, None,
                    None, counters.ctypes.data_as(long_p), ctypes.byref(event), work.ctypes.data_as(double_p))
        return code, t.value, x, event.value

    code, t, x, _ = run(x0, 0.3)
    assert code == 0 and t == 0.3
    reference = solve_ivp(lambda _, y: solver.plant_rhs(y, u, p), (0.0, 0.3), x0, rtol=1e-12, atol=1e-13,
                          method="DOP853")
    assert np.max(np.abs(x - reference.y[:, -1])) < 1e-8
    # robot 3 (2 links: x, y, th_0..th_2, v, w_0..w_2): th_2 = 0.01, w_2 = -0.5 (and its held u):
    # th_2 crosses 0 near t = 0.02
    x1 = np.array(x0)
    block = shape.robot_state_slice(2)
    x1[block.start + 4], x1[block.start + 8] = 0.01, -0.5
    code, t, _, event = run(x1, 0.3)
    assert code == 1 and 0.01 < t < 0.03
    assert event == avoidance_layout(shape)["joint"].index(2, 0)
