"""h(x) of eq. (2): Properties 1 and 2, its derivative, numerics at extreme arguments.

Reference values come from the definition (2) evaluated in mpmath at 60 digits
(independent of pt_core's overflow-free rewriting), and h' from mpmath's
numerical differentiation of that definition.
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pt_core.hfunc import check_h_params, dh, h, h_and_dh, h_scalar

EPS = float(np.finfo(float).eps)

DPS = 60

# a, b in [1e-6, 1e3] on a log scale (Property 1 needs 0 < b <= a)
log_param = st.floats(min_value=-6.0, max_value=3.0, allow_nan=False)
wide_x = st.floats(min_value=-1e300, max_value=1e300, allow_nan=False, allow_infinity=False)


@st.composite
def shape(draw):
    la = draw(log_param)
    lb = draw(st.floats(min_value=-6.0, max_value=la))
    return 10.0 ** la, min(10.0 ** lb, 10.0 ** la)


def h_def(x, a, b):
    """Eq. (2) verbatim, at the ambient mpmath precision."""
    return (mp.exp(a * x) - mp.exp(-b * x)) / (a * mp.exp(a * x) + b * mp.exp(-b * x))


def dh_closed(x, a, b):
    """h' = (a+b)^2 e^{(a-b)x} / (a e^{ax} + b e^{-bx})^2 (no cancellation), ambient precision."""
    return (a + b) ** 2 * mp.exp((a - b) * x) / (a * mp.exp(a * x) + b * mp.exp(-b * x)) ** 2


def _small_extra(x, a, b):
    # e^{ax} - e^{-bx} cancels ~ -log10(c|x|) digits for small c|x|: add them back
    cx = abs(float(x)) * (a + b)
    return int(-math.log10(cx)) + 5 if 0 < cx < 1 else 0


def _large_extra(x, a, b):
    # for large c|x|, h' ~ e^{-c|x|} is a difference of values ~1/a: ~c|x|/2.3 digits more
    cx = abs(float(x)) * (a + b)
    return int(cx / 2.3) + 5 if cx >= 1 else 0


def h_mp(x, a, b):
    """Eq. (2) verbatim, with enough digits for DPS correct ones."""
    with mp.workdps(DPS + _small_extra(x, a, b)):
        return +h_def(mp.mpf(x), mp.mpf(a), mp.mpf(b))


def dh_mp(x, a, b):
    """Numerical derivative (mpmath.diff) of the verbatim eq. (2)."""
    with mp.workdps(DPS + _small_extra(x, a, b) + _large_extra(x, a, b)):
        a, b = mp.mpf(a), mp.mpf(b)
        return +mp.diff(lambda v: h_def(v, a, b), mp.mpf(x))


def rel_err(approx, exact):
    with mp.workdps(DPS):
        exact = mp.mpf(exact)
        if exact == 0:
            return float(abs(mp.mpf(approx)))
        return float(abs(mp.mpf(approx) - exact) / abs(exact))


# --------------------------------------------------------------------------- values

@settings(database=None, derandomize=True, max_examples=300, deadline=None)
@given(x=st.floats(min_value=-700.0, max_value=700.0), ab=shape())
def test_h_matches_definition_to_round_off(x, ab):
    """Where eq. (2) is evaluable in mpmath, pt_core's h agrees to ~1e-14 relative."""
    a, b = ab
    ref = h_mp(x, a, b)
    for val in (h_scalar(x, a, b)[0], float(h_and_dh(np.array([x]), a, b)[0][0]), h(x, a, b)):
        # relative error, except where h itself is below the float resolution of x
        # (measured at most 9.9e-16)
        assert rel_err(val, ref) <= 8e-15 or abs(val - float(ref)) <= 1e-300


@settings(database=None, derandomize=True, max_examples=400, deadline=None)
@given(x=wide_x, ab=shape())
def test_wide_range_finite_signed_and_bounded(x, ab):
    """No overflow/NaN for |x| up to 1e300; sign(h) = sign(x); -1/b <= h <= 1/a (Property 2)."""
    a, b = ab
    val, der = h_scalar(x, a, b)
    vv, dv = h_and_dh(np.array([x, -x]), a, b)
    for v, d in ((val, der), (vv[0], dv[0])):
        assert math.isfinite(v) and math.isfinite(d)
        assert np.sign(v) == np.sign(x)
        assert -1.0 / b <= v <= 1.0 / a
        assert d >= 0.0
    # scalar (math) and vectorised (numpy) code agree to the last bits
    assert vv[0] == pytest.approx(val, rel=2e-15, abs=0.0)        # measured 3.1e-16
    assert dv[0] == pytest.approx(der, rel=2e-15, abs=1e-300)     # measured 2.2e-16
    assert np.sign(vv[1]) == np.sign(-x)


@settings(database=None, derandomize=True, max_examples=300, deadline=None)
@given(x=wide_x, ab=shape())
def test_property1_inequality(x, ab):
    """Property 1: 0 <= |x| h(|x|) <= x h(x) (equality for a = b, h is then odd)."""
    a, b = ab
    lhs = abs(x) * h_scalar(abs(x), a, b)[0]
    rhs = x * h_scalar(x, a, b)[0]
    assert lhs >= 0.0
    assert lhs <= rhs * (1.0 + 4e-16) + 1e-300


def test_property1_zero_iff_zero():
    """h(x) = 0 iff x = 0, down to the smallest subnormal (and for the smallest a, b)."""
    tiny = [5e-324, 1e-320, 2.2e-308, 1e-200, 1e-100]
    for a, b in ((1e-6, 1e-6), (1e-6, 1e-9), (1.0, 1.0), (1e3, 1e3), (1e3, 1e-6)):
        assert h_scalar(0.0, a, b)[0] == 0.0
        assert h(np.array([0.0]), a, b)[0] == 0.0
        for x in tiny:
            for s in (1.0, -1.0):
                v = h_scalar(s * x, a, b)[0]
                vv = h_and_dh(np.array([s * x]), a, b)[0][0]
                assert v != 0.0 and np.sign(v) == s, (a, b, s * x, v)
                assert vv == v


def test_property1_inequality_is_strict_for_b_below_a():
    """For b < a and x < 0 the paper's F(x) = x h(x) - |x| h(|x|) is > 0 (its closed form)."""
    a, b = 2.0, 0.5
    x = -np.linspace(0.1, 20.0, 50)
    F = x * h(x, a, b) - np.abs(x) * h(np.abs(x), a, b)
    closed = x * (b - a) * (np.exp((a + b) * x) + np.exp(-(a + b) * x) - 2) / (
        (a * np.exp(a * x) + b * np.exp(-b * x)) * (b * np.exp(b * x) + a * np.exp(-a * x)))
    assert np.all(F > 0)
    np.testing.assert_allclose(F, closed, rtol=3e-14)     # measured 3.7e-15


@pytest.mark.parametrize("a,b", [(1e-6, 1e-6), (1e-3, 1e-6), (1.0, 1.0), (2.0, 0.5), (1e3, 1.0),
                                 (1e3, 1e3)])
def test_property2_monotone_and_limits(a, b):
    """Strictly increasing where resolvable, bounds 1/a and -1/b reached only at +-inf."""
    x = np.concatenate([-np.logspace(300, -300, 2000), [0.0], np.logspace(-300, 300, 2000)])
    v, d = h_and_dh(x, a, b)
    assert np.all(np.diff(v) >= 0.0)
    # strictly increasing wherever the increase exceeds float resolution of h
    c = a + b
    moderate = np.abs(x[:-1]) * c < 5.0
    assert np.all(np.diff(v)[moderate] > 0.0)
    assert np.all(d >= 0.0) and np.all(d[np.abs(x) * c < 700] > 0.0)
    # measured: identical
    assert h_scalar(math.inf, a, b)[0] == pytest.approx(1.0 / a, rel=1e-15)
    assert h_scalar(-math.inf, a, b)[0] == pytest.approx(-1.0 / b, rel=1e-15)
    assert h_scalar(1e300, a, b)[0] == pytest.approx(1.0 / a, rel=1e-15)
    assert h_scalar(-1e300, a, b)[0] == pytest.approx(-1.0 / b, rel=1e-15)
    # inside the open interval for moderate x
    xm = np.linspace(-5.0 / c, 5.0 / c, 101)
    vm = h(xm, a, b)
    assert np.all(vm < 1.0 / a) and np.all(vm > -1.0 / b)


def test_property2_linear_limit():
    """h -> x as a, b -> 0: the error shrinks linearly with the scale of (a, b) (b != a) and
    quadratically for a = b (h = tanh(a x)/a = x - a^2 x^3/3 + ...).
    """
    x = np.linspace(-50.0, 50.0, 201)
    errs_ab, errs_aa = [], []
    for s in (1e-2, 1e-3, 1e-4, 1e-5):
        errs_ab.append(np.max(np.abs(h(x, 2 * s, s) - x)))
        errs_aa.append(np.max(np.abs(h(x, s, s) - x)))
    r_ab = np.array(errs_ab[:-1]) / np.array(errs_ab[1:])
    r_aa = np.array(errs_aa[:-1]) / np.array(errs_aa[1:])
    assert np.all((r_ab > 8.0) & (r_ab < 12.5)), r_ab     # measured 11.5, 10.4, 10.04
    assert np.all((r_aa > 80.0) & (r_aa < 125.0)), r_aa   # measured 91.0, 99.9, 99.999
    # leading term: h - x = (b - a) x^2 / 2 + O(s^2)
    s = 1e-5
    np.testing.assert_allclose(h(x, 2 * s, s) - x, -s * x ** 2 / 2, rtol=2e-3,
                               atol=1e-12)               # measured 5.0e-4 relative
    assert errs_ab[-1] < 2e-2 and errs_aa[-1] < 1e-5     # measured 1.25e-2, 4.2e-6


def test_tanh_special_case():
    """a = b = 1 gives the standard tanh (paper, below eq. 2)."""
    x = np.linspace(-30, 30, 601)
    np.testing.assert_allclose(h(x, 1.0, 1.0), np.tanh(x), rtol=2e-15,
                               atol=1e-16)               # measured 2.2e-16


# --------------------------------------------------------------------------- derivative

@settings(database=None, derandomize=True, max_examples=150, deadline=None)
@given(x=st.floats(min_value=-300.0, max_value=300.0), ab=shape())
def test_derivative_matches_mpmath(x, ab):
    """h' of pt_core equals mpmath's numerical derivative of the definition (2)."""
    a, b = ab
    assume(abs(x) * (a + b) < 300)  # h' > 1e-130: representable, reference affordable
    ref = dh_mp(x, a, b)
    d1 = h_scalar(x, a, b)[1]
    d2 = float(h_and_dh(np.array([x]), a, b)[1][0])
    d3 = dh(x, a, b)
    for d in (d1, d2, d3):
        assert rel_err(d, ref) <= 4e-13          # measured at most 4.8e-14


@settings(database=None, derandomize=True, max_examples=200, deadline=None)
@given(x=st.floats(min_value=-1e3, max_value=1e3), ab=shape())
def test_derivative_riccati_identity(x, ab):
    """h' = (1 - a h)(1 + b h), the Riccati form used by the jets.

    Exactly (high precision) on the definition where affordable (c|x| < 200), and on
    pt_core's doubles where 1 - a h is not a cancellation (c|x| < 20); everywhere,
    pt_core's h' equals the cancellation-free closed form of h' at 60 digits.
    """
    a, b = ab
    cx = abs(x) * (a + b)
    if cx < 200:
        with mp.workdps(DPS + _small_extra(x, a, b) + _large_extra(x, a, b)):
            am, bm, xm = mp.mpf(a), mp.mpf(b), mp.mpf(x)
            hv = h_def(xm, am, bm)
            ric = (1 - am * hv) * (1 + bm * hv)
            assert abs(ric / dh_closed(xm, am, bm) - 1) < mp.mpf(10) ** (-DPS + 5)
    v, d = h_scalar(x, a, b)
    if cx < 20:
        # the doubles' (1 - a h)(1 + b h) loses cond = 1/|1 - a h| + 1/|1 + b h| (up to
        # e^20) in rounding: measured at most 2.8 eps cond (200000 random (x, a, b) with
        # c|x| < 20; hypothesis found 7.7e-10 at x = 1, a = 10, b = 7.5, cond 2.3e7)
        cond = 1 / abs(1 - a * v) + 1 / abs(1 + b * v)
        assert d == pytest.approx((1 - a * v) * (1 + b * v), rel=10 * EPS * cond, abs=1e-300)
    with mp.workdps(DPS):
        exact = dh_closed(mp.mpf(x), mp.mpf(a), mp.mpf(b))
    if exact > mp.mpf("1e-290"):
        assert rel_err(d, exact) <= 6e-13        # measured at most 7.3e-14
    else:
        # h' <= 1e-290 here, near or below the subnormal range (no relative accuracy left)
        assert 0.0 <= d <= 2e-290                # measured at most 2.6e-306


def test_derivative_closed_form_and_extremes():
    """h' = (a+b)^2 e^{(a-b)x} / (a e^{ax} + b e^{-bx})^2, h'(0) = 1, no overflow at 1e300."""
    a, b = 1.5, 0.25
    x = np.linspace(-40, 40, 161)
    closed = (a + b) ** 2 * np.exp((a - b) * x) / (a * np.exp(a * x) + b * np.exp(-b * x)) ** 2
    np.testing.assert_allclose(dh(x, a, b), closed, rtol=5e-15)     # measured 5.7e-16
    assert dh(0.0, a, b) == 1.0
    for xx in (1e300, -1e300, 1e308, -1e308):
        assert dh(xx, a, b) == 0.0


# --------------------------------------------------------------------------- parameters

@pytest.mark.parametrize("a,b", [(1.0, 2.0), (1e-3, 1e-2), (1.0, 0.0), (1.0, -1.0), (-1.0, -2.0)])
def test_invalid_shape_names_h_b(a, b):
    """b > a or b <= 0 is rejected, naming h_b and the rule."""
    with pytest.raises(ValueError, match=r"h\.h_b: must (be <= h\.h_a|lie in \[1e-09, 1e\+06\])"):
        h(0.5, a, b)
    with pytest.raises(ValueError, match=r"ntv\.h_b"):
        check_h_params(a, b, "ntv")
    with pytest.raises(ValueError, match=r"h_b"):
        dh(0.5, a, b)


@pytest.mark.parametrize("a,b", [(math.nan, 1.0), (1.0, math.inf), ("x", 1.0)])
def test_invalid_shape_not_finite(a, b):
    with pytest.raises(ValueError, match=r"h\.h_[ab]"):
        check_h_params(a, b)


def test_valid_shape_accepted():
    assert check_h_params(1.0, 1.0) == (1.0, 1.0)
    assert check_h_params(1e3, 1e-6) == (1e3, 1e-6)
