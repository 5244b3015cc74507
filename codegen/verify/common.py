"""What the term, Theorem 2 and sympy checks share: the obstacle families, the error measure, one robot's named terms.

At the bottom of the package with :mod:`.report`: :mod:`.terms`,
:mod:`.theorem2` and :mod:`.symbolic` each read these, and keeping them here
(not in one of those three) keeps the three independent of each other.
"""
from __future__ import annotations

import numpy as np

from ..layout import terms_layout
from ..shape import Shape

# Obstacle families of L and the weights that switch each on.
FAMILIES = {
    "walls": ("alpha",),
    "ellipses": ("gamma",),
    "rods": ("sigma",),
    "other robots": ("phi",),
    "limits": ("beta", "xi"),
}


# _errors and _split_terms keep their leading underscore: they are the package's
# own helpers (terms and theorem2 import them), not names for its users.
def _errors(candidate, exact):
    """Absolute and relative errors; the relative floor is 1e-12 of the term's largest value."""
    candidate, exact = np.asarray(candidate, float), np.asarray(exact, float)
    diff = np.abs(candidate - exact)
    scale = np.max(np.abs(exact)) if exact.size else 0.0
    floor = 1e-12 * scale if scale > 0 else 1e-300
    rel = diff / np.maximum(np.abs(exact), floor)
    bad = ~np.isfinite(candidate) | ~np.isfinite(exact)
    diff = np.where(bad, np.inf, diff)
    rel = np.where(bad, np.inf, rel)
    return diff, rel


def _split_terms(shape: Shape, terms):
    """Named terms of one robot from its terms row (layout order)."""
    T = terms_layout(shape)
    B = shape.bodies

    def get(name):
        f = T[name]
        return list(terms[f.offset:f.offset + f.size])

    body = get("f_body")
    return {"f_1": get("f_1")[0], "f_2": get("f_2")[0], "f_x": body[0::2], "f_y": body[1::2],
            "g_theta": get("g_theta"), "g_v": get("g_v")[0], "g_omega": get("g_omega"),
            "G_1": get("G_1")[0], "G_omega": get("G_omega"), "bodies": B}
