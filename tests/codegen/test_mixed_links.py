"""Robots with different numbers of links in one problem (issue 21, item 2): shape, layouts, model, commands.

- the Shape API of a mixed fleet (per-robot views; the uniform-only ones fail loudly);
- the layouts: p, the avoidance values and the named terms padded to the largest
  robot, the state ragged (robot i's block at robot_state_starts[i]);
- the model at mixed shapes against tests/oracle.py (written from the paper, here
  with each robot's own n_i), against central differences of its own L, and a
  fleet whose robots do not interact (phi = 0, far apart) against each robot's
  single-robot problem;
- the commands: mmgen generate at a mixed shape, and what refuses one in a line.

The generated C at mixed shapes: tests/codegen/test_mixed_solver.py.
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

# ------------------------------------------------------------------ the shape

def test_a_mixed_shape_has_per_robot_blocks_and_its_own_name():
    from mmgen.shape import Shape

    shape = Shape(4, (3, 3, 1, 2), 7, 7)
    assert not shape.uniform and shape.links == (3, 3, 1, 2) and shape.link_counts == (3, 3, 1, 2)
    assert shape.max_links == 3 and shape.distinct_link_counts == (1, 2, 3)
    assert [shape.robot_links(i) for i in range(4)] == [3, 3, 1, 2]
    assert [shape.robot_bodies(i) for i in range(4)] == [4, 4, 2, 3]
    assert shape.robot_state_sizes == (11, 11, 7, 9)
    assert shape.robot_state_starts == (0, 11, 22, 29) and shape.state_size == 38
    assert shape.robot_state_slice(3) == slice(29, 38)
    assert shape.robot_control_starts == (0, 5, 10, 13) and shape.control_size == 17
    assert shape.name == "mm_N4_n3-3-1-2_q7_z7"
    assert Shape(*shape.as_tuple()) == shape
    assert Shape(4, [3, 3, 1, 2], 7, 7) == shape


@pytest.mark.parametrize("view", ["n", "bodies", "robot_state_size"])
def test_a_uniform_only_view_of_a_mixed_shape_is_a_type_error_naming_the_per_robot_views(view):
    """An unported use must fail in tests (TypeError), not become a user message (ShapeError)."""
    from mmgen.shape import Shape, ShapeError

    with pytest.raises(TypeError) as info:
        getattr(Shape(4, (3, 3, 1, 2)), view)
    assert not isinstance(info.value, ShapeError)
    assert f"Shape.{view} is undefined when robots have different numbers of links: use the per-robot views" \
        in str(info.value)


def test_a_mixed_shape_is_sized_as_its_layouts_are():
    from mmgen.layout import avoidance_layout, parameter_layout, state_layout
    from mmgen.shape import Shape

    shape = Shape(4, (3, 3, 1, 2), 7, 7)
    sizes = shape.array_sizes()
    assert sizes["parameters"] == parameter_layout(shape).size
    assert sizes["avoidance values"] == avoidance_layout(shape).size
    assert sizes["state"] == state_layout(shape).size == 38


def test_a_too_large_mixed_shape_is_refused_naming_its_link_counts():
    from mmgen.shape import Shape, ShapeError

    with pytest.raises(ShapeError) as info:
        Shape(2, (1, 300))
    assert str(info.value).startswith("shape N=2, n=1,300, q=0, z=0 is too large: links (n) must be <= 256")


# ------------------------------------------------------------------ the layouts

def test_p_of_a_mixed_shape_is_the_largest_robots_uniform_layout():
    """Padding: the same fields at the same offsets as the uniform shape of n = max n_i."""
    from mmgen.layout import avoidance_layout, parameter_layout, terms_layout
    from mmgen.shape import Shape

    mixed, largest = Shape(4, (3, 3, 1, 2), 7, 7), Shape(4, 3, 7, 7)
    for layout in (parameter_layout, avoidance_layout, terms_layout):
        assert layout(mixed).describe() == layout(largest).describe()


def test_the_state_of_a_mixed_shape_is_one_block_per_robot_of_its_own_size():
    from mmgen.layout import robot_state_layout, state_layout, state_slot_names
    from mmgen.shape import Shape

    shape = Shape(3, (3, 1, 2))
    fields = state_layout(shape).fields
    assert [(f.name, f.offset, f.size) for f in fields] == [("robot_1", 0, 11), ("robot_2", 11, 7),
                                                            ("robot_3", 18, 9)]
    assert robot_state_layout(shape, 1)["omega"].size == 2
    names = state_slot_names(shape)
    assert len(names) == 27 and names[11] == "robot2.x" and names[17] == "robot2.omega[body=1]"
    assert names[18] == "robot3.x"


def test_the_parameter_view_gives_each_robot_its_own_links_and_weights():
    from mmgen.layout import parameter_layout
    from mmgen.model import ParameterView
    from mmgen.shape import Shape

    shape = Shape(3, (3, 1, 2))
    p = np.arange(parameter_layout(shape).size, dtype=float)
    view = ParameterView(shape, list(p))
    layout = parameter_layout(shape)
    robot = view.robot(1)
    start = layout["link_length"].index(1, 0)
    assert robot.link_length == [start, start + 1]
    assert robot.wmax == [layout["wmax"].index(1, 0)]
    assert len(view.beta(1)) == 3 and len(view.delta(1)) == 3 and len(view.xi(1)) == 1
    assert view.xi(2) == list(p[layout["xi"].slice(2)][:3])


# ------------------------------------------------------------------ the model against the oracle

@pytest.fixture(scope="module", params=MIXED, ids=lambda s: "N{}_n{}".format(s[0], "-".join(map(str, s[1]))))
def mixed_problem(request):
    from mmgen.reference import full_functions
    from mmgen.shape import Shape

    shape_tuple = request.param
    P, x = oracle.random_problem(shape_tuple, seed=5)
    return Shape(*shape_tuple), P, x, full_functions(Shape(*shape_tuple))


def test_the_model_at_a_mixed_shape_equals_the_oracle(mixed_problem):
    """L, every avoidance value (the padding +inf), the gradient, the controls and xdot."""
    shape, P, x, f = mixed_problem
    p = oracle.pack(P)
    assert float(f["lyapunov"](x, p)) == pytest.approx(oracle.lyapunov(P, x), rel=1e-13)
    grad = oracle.gradient(P, x)
    u, xdot = oracle.controls_and_xdot(P, x, grad)
    avoid = oracle.flat_avoidance(P, x)
    got = np.array(f["avoidance"](x, p)).ravel()
    assert np.array_equal(np.isinf(got), np.isinf(avoid)) and np.isinf(avoid).sum() > 0
    finite = np.isfinite(avoid)
    assert relative(got[finite], avoid[finite]) < 1e-13
    assert relative(np.array(f["gradient"](x, p)).ravel(), grad) < 1e-12
    assert relative(np.array(f["controls"](x, p)).ravel(), u) < 1e-11
    assert relative(np.array(f["rhs"](x, p)).ravel(), xdot) < 1e-11


def test_the_oracle_gradient_at_a_mixed_shape_against_central_differences(mixed_problem):
    shape, P, x, _ = mixed_problem
    assert relative(oracle.central_gradient(P, x), oracle.gradient(P, x)) < 1e-6


def test_the_model_gradient_at_a_mixed_shape_against_central_differences_of_its_own_L(mixed_problem):
    from mmgen import model
    from mmgen.mathops import FloatOps

    shape, P, x, f = mixed_problem
    p = list(oracle.pack(P))
    central = central_differences(lambda z: model.lyapunov(FloatOps(), shape, list(z), p), x)
    assert relative(central, np.array(f["gradient"](x, p)).ravel()) < 1e-6

def test_robots_that_do_not_interact_are_each_their_own_single_robot_problem(mixed_problem):
    """phi = 0 (no coupling term): robot i's xdot, gradient and share of L in the mixed
    model are its single-robot model's to round-off."""
    from mmgen.reference import full_functions
    from mmgen.shape import Shape

    shape, P, x, f = mixed_problem
    P = P.with_(phi=np.zeros_like(P.phi))
    p = oracle.pack(P)
    xdot = np.array(f["rhs"](x, p)).ravel()
    grad = np.array(f["gradient"](x, p)).ravel()
    total = 0.0
    for i in range(shape.N):
        single = oracle.single_robot(P, i)
        g = full_functions(Shape(1, P.links(i), shape.q, shape.z))
        block = shape.robot_state_slice(i)
        ps, xs = oracle.pack(single), x[block]
        assert relative(xdot[block], np.array(g["rhs"](xs, ps)).ravel()) < 1e-14, f"robot {i + 1}"
        assert relative(grad[block], np.array(g["gradient"](xs, ps)).ravel()) < 1e-14, f"robot {i + 1}"
        total += float(g["lyapunov"](xs, ps))
    assert float(f["lyapunov"](x, p)) == pytest.approx(total, rel=1e-14)

# ------------------------------------------------------------------ the commands

def test_mmgen_generates_a_mixed_fleet_from_links_per_robot(tmp_path):
    """As a user runs it: the solver's files, and the note that the rest is not generated yet."""
    from support import run_mmgen

    proc = run_mmgen("generate", "--links", "3,3,1,2", "--robots", "4", "--no-compile", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("solver mm_N4_n3_3_1_2_q7_z7: N=4 robots, n=3,3,1,2 links (robot by robot)")
    assert lines[1].startswith("  state size 38, ")
    folder = tmp_path / "generated" / "mm_N4_n3_3_1_2_q7_z7"
    assert sorted(p.name for p in folder.iterdir()) == sorted(f"mm_N4_n3_3_1_2_q7_z7{suffix}"
                                                              for suffix in SOLVER_FILES)


@pytest.mark.parametrize("args, line", [
    (("--links", "3,3,1", "--robots", "4"),
     "mmgen: error: links (n): expected one count for every robot or 4 (one per robot), got 3"),
    (("--links", "3,1", "--robots", "2", "--controller", "printed"),
     "mmgen: error: controller printed: robots with different numbers of links (3,1) are generated with the "
     "exact controller only (for now)"),
    (("verify", "--links", "2,1", "--robots", "2"),
     "mmgen verify: error: --links 2,1: robots with different numbers of links are not checked by mmgen verify "
     "yet (mmgen generate builds their solver)"),
])
def test_what_is_not_there_yet_for_a_mixed_fleet_is_refused_in_one_line(tmp_path, args, line):
    from support import run_mmgen

    proc = run_mmgen(*args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.strip().splitlines() == [line]
    assert not (tmp_path / "generated").exists()
