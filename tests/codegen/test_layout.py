"""codegen/layout.py: where a field, or one block of it, lies in its flat vector."""
from __future__ import annotations

import numpy as np
import pytest

from mmgen.layout import parameter_layout
from mmgen.shape import Shape

SHAPES = [Shape(1, 1, 0, 0), Shape(3, 2, 2, 0), Shape(2, 3, 1, 2)]


@pytest.mark.parametrize("shape", SHAPES, ids=lambda s: s.name)
def test_a_fields_slice_holds_its_elements_in_row_major_order(shape):
    layout = parameter_layout(shape)
    for f in layout:
        assert f.slice() == slice(f.offset, f.offset + f.size)
        if not f.dims or 0 in f.extents:
            continue
        inner = f.size // f.extents[0]
        for i in range(f.extents[0]):
            block = f.slice(i)
            assert (block.start, block.stop) == (f.offset + i * inner, f.offset + (i + 1) * inner)
            first = (i,) + (0,) * (len(f.dims) - 1)
            assert block.start == f.index(*first)
        whole = (0,) * len(f.dims)
        assert f.slice(*whole) == slice(f.index(*whole), f.index(*whole) + 1)


def test_view_reshapes_and_writes_through():
    shape = Shape(2, 2, 1, 1)
    layout = parameter_layout(shape)
    p = np.arange(layout.size, dtype=float)
    rod = layout["rod"]
    assert rod.view(p).shape == (1, 4) and list(rod.view(p)[0]) == list(range(rod.offset, rod.offset + 4))
    assert layout["alpha"].view(p, 1).shape == (4 * shape.bodies,)
    assert layout["vmax"].view(p).shape == (2,) and layout["vmax"].view(p, 1).shape == ()
    assert layout["link_length"].view(p, 1).shape == (shape.bodies,)
    p[layout["delta"].slice(1)] *= 0
    assert not p[layout["delta"].slice(1)].any() and p[layout["delta"].slice(0)].all()


def test_slice_refuses_indices_outside_the_field():
    f = parameter_layout(Shape(2, 1, 0, 0))["target"]
    with pytest.raises(IndexError):
        f.slice(2)
    with pytest.raises(IndexError):
        f.slice(0, 0, 0)
