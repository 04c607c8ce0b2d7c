"""exp, tanh and sin for the twin's compiled loop, written so that the compiler vectorises them.

The stage twin (:mod:`ddtp.plant.twin`) evaluates a saturation (tanh), a Stribeck friction (exp),
a smoothed sign (tanh) and a cogging force (sin) for every axis of every trajectory at every
10 kHz control step.  Calls to the C library's functions cannot be vectorised by numba (there is
no vector math library behind it here), and were 60 % of the loop's time; these are the classic
range reduction + polynomial implementations in plain arithmetic, which the compiler turns into
AVX-512 code.  Accuracy: within 2 units in the last place of the correctly rounded value on the
ranges the twin uses (``tests/test_twin.py`` checks them against numpy); the twin's logged output
is quantised to the encoder's 0.1 um, so such differences reach the log only where a position
falls within 1e-16 of a quantisation step.  (Written here: no maintained library provides
numba-vectorisable elementary functions.)
"""

from __future__ import annotations

import numba
import numpy as np

_LOG2E = 1.4426950408889634
_LN2_HI = 6.93147180369123816490e-01  # ln 2 split so that k * _LN2_HI is exact (Cody and Waite)
_LN2_LO = 1.90821492927058770002e-10
_EXP_MIN = -708.0  # below: the result is subnormal; returned as 0
_EXP_MAX = 709.0
# 2^k for k = -1022 .. 1023 (the exponent of a normal double), looked up rather than built from bits
_POW2 = np.ldexp(1.0, np.arange(-1022, 1024)).astype(np.float64)
_POW2_OFFSET = 1022
# Taylor coefficients of e^r on |r| <= ln2 / 2 (degree 13: the remainder is below 1e-17 relative)
_EXP_C = np.array([1.0 / float(np.prod(np.arange(1, k + 1))) for k in range(14)])

# tanh x = sum_n c_n x^(2n-1) (Maclaurin, Bernoulli numbers), 18 terms: below 4e-17 relative for |x| <= 0.55
_TANH_C = np.array(
    [
        1.0,
        -0.33333333333333333333,
        0.13333333333333333333,
        -0.053968253968253968254,
        0.021869488536155202822,
        -0.0088632355299021965689,
        0.0035921280365724810169,
        -0.0014558343870513182682,
        0.00059002744094558598138,
        -0.00023912911424355248149,
        0.000096915379569294503256,
        -0.000039278323883316834053,
        0.000015918905069328964741,
        -6.4516892156554307632e-6,
        2.6147711512907545543e-6,
        -1.0597268320104654351e-6,
        4.2949110782738058548e-7,
        -1.740661896357164778e-7,
    ]
)
_TANH_SERIES_MAX = 0.55
_TANH_ONE = 22.0  # tanh(x) rounds to +-1 beyond this

_TWO_OVER_PI = 0.63661977236758134308
_PIO2_HI = 1.57079632673412561417e00  # pi / 2 in two parts (Cody and Waite)
_PIO2_LO = 6.07710050650619224932e-11
# sin r and cos r on |r| <= pi / 4: Taylor to r^19 and r^18
_SIN_C = np.array([(-1.0) ** k / float(np.prod(np.arange(1, 2 * k + 2))) for k in range(10)])
_COS_C = np.array([(-1.0) ** k / float(np.prod(np.arange(1, 2 * k + 1))) for k in range(10)])


@numba.njit(cache=True, inline="always", error_model="numpy")
def exp(x):  # pragma: no cover - compiled
    """e^x for x in [-708, 709] (0 below, as the twin needs)."""
    xc = min(max(x, _EXP_MIN), _EXP_MAX)
    k = np.rint(xc * _LOG2E)
    r = (xc - k * _LN2_HI) - k * _LN2_LO
    p = _EXP_C[13]
    for i in range(12, -1, -1):
        p = p * r + _EXP_C[i]
    return p * _POW2[int(k) + _POW2_OFFSET] if x >= _EXP_MIN else 0.0


@numba.njit(cache=True, inline="always", error_model="numpy")
def tanh(x):  # pragma: no cover - compiled
    """tanh x: its series near 0, (1 - e^{-2|x|}) / (1 + e^{-2|x|}) beyond, +-1 past 22."""
    a = abs(x)
    x2 = x * x
    s = _TANH_C[17]
    for i in range(16, -1, -1):
        s = s * x2 + _TANH_C[i]
    series = s * x
    t = exp(-2.0 * min(a, _TANH_ONE))
    far = (1.0 - t) / (1.0 + t)
    far = far if x >= 0.0 else -far
    out = series if a <= _TANH_SERIES_MAX else far
    return out if a < _TANH_ONE else (1.0 if x > 0.0 else -1.0)


@numba.njit(cache=True, inline="always", error_model="numpy")
def sin(x):  # pragma: no cover - compiled
    """sin x for |x| up to about 1e5 (two-part reduction by pi / 2)."""
    n = np.rint(x * _TWO_OVER_PI)
    r = (x - n * _PIO2_HI) - n * _PIO2_LO
    r2 = r * r
    s = _SIN_C[9]
    c = _COS_C[9]
    for i in range(8, -1, -1):
        s = s * r2 + _SIN_C[i]
        c = c * r2 + _COS_C[i]
    s = s * r
    q = n - 4.0 * np.floor(0.25 * n)  # the quadrant, 0 .. 3 (as a float: vectorises)
    return s if q == 0.0 else (c if q == 1.0 else (-s if q == 2.0 else -c))


@numba.njit(cache=True)
def _apply(kind, x, out):  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        if kind == 0:
            out[i] = exp(x[i])
        elif kind == 1:
            out[i] = tanh(x[i])
        else:
            out[i] = sin(x[i])


def evaluate(name: str, x: np.ndarray) -> np.ndarray:
    """One of ``exp``, ``tanh``, ``sin`` over an array (for tests and inspection)."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    out = np.empty_like(x)
    _apply({"exp": 0, "tanh": 1, "sin": 2}[name], x, out)
    return out
