"""The measurement noise of the sampled loop: Gaussian, counter based, the same in C.

Sample k's noise on state component j is a function of (seed, k, j) alone, not of a generator's
history: the same seed gives the same noise in any process, with any number of workers, and the
C example (examples/sampled_loop.c, ``normal``) computes the same numbers, so it reproduces a
noisy ``mmgen simulate`` run.  Two uniforms from SplitMix64 (Steele, Lea, Flood 2014) of the
counters 2 c and 2 c + 1, c = k STATE_SIZE + j, give one normal by Box-Muller:

    key = mix(seed + G),  word(i) = mix(key + (i + 1) G)      (mod 2^64, G = 0x9E3779B97F4A7C15)
    u(i) = ((word(i) >> 11) + 0.5) 2^-53                       (in (0, 1), never 0)
    normal(k, j) = sqrt(-2 ln u(2c)) cos(2 pi u(2c + 1))
"""
from __future__ import annotations

import numpy as np

GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1, _M2 = np.uint64(0xBF58476D1CE4E5B9), np.uint64(0x94D049BB133111EB)
_S30, _S27, _S31, _S11 = (np.uint64(s) for s in (30, 27, 31, 11))


def _mix(z: np.ndarray) -> np.ndarray:
    z = (z ^ (z >> _S30)) * _M1
    z = (z ^ (z >> _S27)) * _M2
    return z ^ (z >> _S31)


def _uniform(key: np.ndarray, counter: np.ndarray) -> np.ndarray:
    word = _mix(key + (counter + np.uint64(1)) * GOLDEN)
    return ((word >> _S11).astype(np.float64) + 0.5) * 2.0 ** -53


def normals(seed: int, sample: int, size: int) -> np.ndarray:
    """The ``size`` standard normals of sample ``sample`` (one per state component)."""
    with np.errstate(over="ignore"):                   # uint64 arithmetic wraps, as in C
        key = _mix(np.array([seed], dtype=np.uint64) + GOLDEN)
        c = np.uint64(sample) * np.uint64(size) + np.arange(size, dtype=np.uint64)
        u1 = _uniform(key, np.uint64(2) * c)
        u2 = _uniform(key, np.uint64(2) * c + np.uint64(1))
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)
