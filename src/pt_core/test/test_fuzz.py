"""Property-based fuzzing of pt_core's public API.

Random orders 1..8, gains, shapes of h, states over 300+ decades of magnitude and sample
times around the singular time tp (just below, at, after, +-inf, 1e9), for every law of the
registry (each drawn from its ``LawSpec.example``, with tp, u_max, the guard and system.a),
the observer step, the plant step and h:

* valid input never gives a non-finite output;
* invalid input (configuration values of any type, states of the wrong length, NaN) raises
  nothing but ``ValueError``.

"Valid" is the documented domain: parameters that the laws' builders accept, states with
|x_i| <= 10^e, e = ``LawSpec.max_state_exponent(n)`` (the bounded-h laws NTV and SMC:
200 / n, since phi_n is a polynomial of degree up to n - 1 in x times bounded derivatives of
h, so the true value of u itself exceeds 1e308 beyond that, e.g. x2 = -1e62 at n = 6 gives
u = -inf; the linear laws: 6, their u grows like mu^n |x| and a sampled loop never reaches
such states), for the observer step |u|, |y| <= 1e6 with the guard that docs/usage.md and
docs/observer.md require (``freeze_before >= rate_factor * dt / substeps``); for the plant
step |x|, |u| <= 1e6, |a_i| <= 10, dt <= 0.01.  Derandomized, so every run draws the same
examples.
"""

from __future__ import annotations

import math
import os
import random

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from pt_core.baselines import ntv_linear_limit_gains
from pt_core.config import build_controller
from pt_core.hfunc import h_and_dh, h_scalar
from pt_core.nodes import node_specs, resolve_params
from pt_core.observer import PrescribedTimeObserver
from pt_core.observer_gains import frozen_rate_factor
from pt_core.plant import CanonicalPlant, Disturbance, MeasurementNoise
from pt_core.registry import law, law_names

#: Examples per fuzz test (300; test_adding_a_law.py's run of these tests on a throw-away
#: law sets PT_CORE_FUZZ_EXAMPLES=50).
FUZZ_EXAMPLES = int(os.environ.get("PT_CORE_FUZZ_EXAMPLES", "300"))
FUZZ = settings(max_examples=FUZZ_EXAMPLES, deadline=None, database=None, derandomize=True,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

orders = st.integers(1, 8)


def log_uniform(lo: float, hi: float):
    """Positive floats spread evenly over the decades of [lo, hi]."""
    return st.floats(math.log10(lo), math.log10(hi)).map(lambda e: 10.0 ** e)


def magnitude(max_exp: int):
    """0 or +-10^e with e in [-300, max_exp]: a state entry of any size."""
    return st.one_of(st.just(0.0), st.tuples(st.sampled_from([-1.0, 1.0]),
                                              st.floats(-300.0, float(max_exp)))
                     .map(lambda se: se[0] * 10.0 ** se[1]))


def states(n: int, max_exp: int):
    return st.lists(magnitude(max_exp), min_size=n, max_size=n)


def times(tp: float):
    """Sample times around the singular time: below, at, just after, far after, a clock
    jump, negative, +-inf, and anywhere in [0, 3 tp].
    """
    return st.one_of(
        st.sampled_from([0.0, tp, math.nextafter(tp, 0.0), math.nextafter(tp, math.inf),
                         tp + 1e-12, tp + 5.0, 1e9, -1.0, math.inf, -math.inf]),
        st.integers(0, 16).map(lambda e: tp - 10.0 ** -e),
        st.floats(0.0, 3.0 * tp))


def hurwitz(m: int):
    """Coefficients c_1..c_m of a Hurwitz s^m + c_1 s^(m-1) + ... (real roots in [-10, -0.1])."""
    return st.lists(st.floats(0.1, 10.0), min_size=m, max_size=m).map(
        lambda roots: [float(c) for c in np.poly([-r for r in roots])[1:]])


@st.composite
def h_shape(draw):
    a = draw(log_uniform(1e-3, 1e3))
    b = min(a, draw(log_uniform(1e-3, 1e3)))
    return a, b


def randoms():
    """A :class:`random.Random` whose every draw Hypothesis makes (and shrinks)."""
    return st.randoms(use_true_random=False)


def _law_order(data, name: str) -> int:
    return data.draw(st.integers(max(1, law(name).min_order), 8))


def _check_law(data, ctrl, tp: float, max_exp: int) -> None:
    """u finite at any time around tp for states with |x_i| <= 10^max_exp."""
    x = data.draw(states(ctrl.n, max_exp))
    for t in data.draw(st.lists(times(tp), min_size=1, max_size=6)):
        out = ctrl.compute(t, x)
        assert all(math.isfinite(v) for v in out), (t, x, out)
        assert out.phase in (0, 1, 2)
        if ctrl.u_max > 0.0:
            assert abs(out.u) <= ctrl.u_max and out.saturated == (abs(out.u_raw) > ctrl.u_max)
        ub = ctrl.compute_batch(t, np.array(x, dtype=float).reshape(-1, 1))
        assert np.all(np.isfinite(ub)), (t, x, ub)


@pytest.mark.parametrize("name", law_names())
@FUZZ
@given(data=st.data())
def test_every_law_finite_for_any_state_and_time(name, data, law_params):
    """Each law as the controller builds it, from its example parameters, around tp."""
    n = _law_order(data, name)
    p = law_params(name, n, data.draw(randoms()))
    _check_law(data, build_controller(p), p["tp"], law(name).max_state_exponent(n))


# -- observer and plant ---------------------------------------------------------------------
@st.composite
def observers(draw):
    n = draw(orders)
    T = draw(log_uniform(0.1, 100.0))
    m0 = draw(st.integers(1, 5))
    dt = draw(log_uniform(1e-5, 1e-2))
    sub = draw(st.integers(1, 10))
    # the documented guard of the sampled observer: freeze_before >= rate_factor * h
    fb_min = frozen_rate_factor(n, m0) * dt / sub
    assume(fb_min < 0.5 * T)
    fb = draw(st.floats(fb_min, 0.5 * T))
    sb = draw(st.one_of(st.just(0.0), st.floats(0.0, 0.5 * T)))
    obs = PrescribedTimeObserver(
        draw(st.lists(st.floats(-10, 10), min_size=n, max_size=n)), [1.0] + [0.0] * (n - 1),
        T, m0, draw(hurwitz(n)), draw(states(n, 6)),
        after_T=draw(st.sampled_from(["constant_gains", "open_loop"])), freeze_before=fb,
        switch_before=sb, output_hold=draw(st.sampled_from(["linear", "zero"])),
        substeps=sub)
    return obs, dt


bounded = st.floats(-1e6, 1e6)


@FUZZ
@given(st.data(), observers())
def test_observer_step_finite_around_T(data, obs_dt):
    """Steps starting anywhere around T (before, straddling, at, after) from any estimate,
    with bounded u and y: the estimate stays finite.
    """
    obs, dt = obs_dt
    T = obs.T
    t0 = data.draw(st.one_of(st.floats(0.0, 2.0 * T), st.just(T - dt / 2),
                             st.integers(0, 12).map(lambda e: T - 10.0 ** -e)))
    y = data.draw(bounded)
    for i in range(data.draw(st.integers(1, 5))):
        u, y1 = data.draw(bounded), data.draw(bounded)
        xhat = obs.step(t0 + i * dt, dt, u, y, y1)
        y = y1
        assert np.all(np.isfinite(xhat)), (t0, i, xhat)
        assert np.all(np.isfinite(obs.gains(t0 + i * dt)))


@FUZZ
@given(orders.flatmap(lambda n: st.tuples(
    st.just(n), st.lists(st.floats(-10, 10), min_size=n, max_size=n),
    st.lists(st.floats(-1e6, 1e6), min_size=n, max_size=n))),
    bounded, st.floats(0.0, 1e3), log_uniform(1e-6, 1e-2), st.integers(1, 10),
    st.sampled_from(["none", "example3", "sinusoids"]))
def test_plant_step_finite_for_bounded_inputs(nax, u, t0, dt, sub, dist):
    n, a, x = nax
    assume(dist != "example3" or n >= 2)
    d = Disturbance(dist, [0.5, 0.1], [1.0, 7.0], [0.0, 1.0], n=n) if dist != "none" \
        else Disturbance()
    plant = CanonicalPlant(a, None, d, MeasurementNoise("sine", 1e-3, 3.0), substeps=sub)
    x1 = plant.step(np.array(x), u, t0, dt)
    assert x1.shape == (n,) and np.all(np.isfinite(x1))
    assert math.isfinite(plant.output(x1, 1, t0 + dt))


@FUZZ
@given(st.floats(allow_nan=False), h_shape())
def test_h_finite_and_bounded_for_any_finite_x(x, ab):
    a, b = ab
    v, d = h_scalar(x, a, b)
    assert math.isfinite(v) and math.isfinite(d) and d >= 0.0
    assert -1.0 / b <= v <= 1.0 / a
    vv, dv = h_and_dh(np.array([x]), a, b)
    assert np.isfinite(vv[0]) and np.isfinite(dv[0])


# -- invalid input: only ValueError ------------------------------------------------------------
junk = st.one_of(st.none(), st.booleans(), st.integers(-5, 10), st.text(max_size=3),
                 st.floats(allow_nan=True, allow_infinity=True),
                 st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=9),
                 st.dictionaries(st.text(max_size=2), st.integers(), max_size=2))


def _maybe(valid):
    """The valid value, or (half of the time) junk of any type."""
    return st.one_of(st.just(valid), junk)


def _only_value_error(fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except ValueError:
        return None


def _law_arguments(name: str) -> list[str]:
    """The parameters a law's builder reads: the common ones, tp, u_max, the guard, its own."""
    return ["order", "system.a", "tp", "u_max", "guard.freeze_before",
            "guard.switch_before"] + [s.name for s in law(name).params]


@pytest.mark.parametrize("name", law_names())
@FUZZ
@given(data=st.data())
def test_law_builders_raise_only_value_error(name, data, law_params):
    """Straight to ``LawSpec.build`` (no file check in front): any of its values replaced
    by junk of any type, the law's class refuses it with ``ValueError`` only.
    """
    p = dict(law_params(name, 3 if law(name).min_order <= 3 else law(name).min_order,
                        data.draw(randoms())))
    for key in _law_arguments(name):
        p[key] = data.draw(_maybe(p[key]))
    _only_value_error(law(name).build, p)


@FUZZ
@given(st.data())
def test_linear_limit_gains_raise_only_value_error(data):
    _only_value_error(ntv_linear_limit_gains, data.draw(_maybe(3)), data.draw(_maybe(0.5)))


@FUZZ
@given(st.data())
def test_observer_and_plant_constructors_raise_only_value_error(data):
    d = data.draw
    _only_value_error(PrescribedTimeObserver, d(_maybe([0.0, 0.0])), d(_maybe([1.0, 0.0])),
                      d(_maybe(4.0)), d(_maybe(3)), d(_maybe([1.0, 1.0])), d(_maybe([0.0, 0.0])),
                      after_T=d(_maybe("constant_gains")), freeze_before=d(_maybe(0.01)),
                      switch_before=d(_maybe(0.0)), output_hold=d(_maybe("linear")),
                      substeps=d(_maybe(1)))
    _only_value_error(CanonicalPlant, d(_maybe([0.0, 0.0])), d(_maybe([1.0, 0.0])),
                      substeps=d(_maybe(4)))
    _only_value_error(Disturbance, d(_maybe("sinusoids")), d(_maybe([1.0])), d(_maybe([2.0])),
                      d(_maybe([0.0])), seed=d(_maybe(0)))
    _only_value_error(MeasurementNoise, d(_maybe("gaussian")), d(_maybe(0.0)), d(_maybe(0.0)),
                      d(_maybe(0.0)), d(_maybe(0.1)), d(_maybe(1)))


@pytest.mark.parametrize("name", law_names())
@FUZZ
@given(data=st.data())
def test_build_controller_from_any_parameters_raises_only_value_error(name, data):
    """A parameter file's values of any type for any of the law's parameters: the file
    check and the builder raise ``ValueError`` only; what they accept computes.
    """
    names = sorted(s.name for s in node_specs("controller", name))
    overrides = data.draw(st.dictionaries(st.sampled_from(names), junk, max_size=4))
    ctrl = _only_value_error(lambda: build_controller(resolve_params(
        "controller", {"law": name, **overrides})))
    if ctrl is not None:
        _only_value_error(ctrl.compute, 1.0, [0.1] * ctrl.n)


@pytest.mark.parametrize("name", law_names())
@FUZZ
@given(data=st.data())
def test_compute_with_a_bad_state_raises_only_value_error(name, data, law_params):
    """Wrong length, NaN, Inf in x, NaN t: ValueError or some output, never another error."""
    n = max(3, law(name).min_order)
    ctrl = build_controller(law_params(name, n, data.draw(randoms()), tp=6.0))
    x = data.draw(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=6))
    t = data.draw(st.one_of(times(6.0), st.just(math.nan)))
    for call in (lambda: ctrl.compute(t, x),
                 lambda: ctrl.compute_batch(t, np.array(x, dtype=float).reshape(-1, 1))):
        try:
            call()
        except ValueError:
            pass
    if len(x) != n:          # a wrong length is always reported
        with pytest.raises(ValueError):
            ctrl.compute(t, x)


@pytest.mark.filterwarnings("error::RuntimeWarning")   # also those of generated code
@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("name", law_names())
@pytest.mark.parametrize("x", [[0.0, 0.0, 1.3871089003567252e269], [1e300, -1e300, 1e300],
                               [math.inf, 0.0, math.nan]])
def test_a_huge_state_just_before_tp_gives_the_same_output_in_batch(name, seed, x, law_params):
    """A huge state just before tp (where the batch Song 2017 law once warned on overflow,
    an error here, while the scalar law returned -inf, and the batch NTV chain warned too):
    both forms give the same u, finite or not, and no warning; each law at order 3 (or its
    smallest, x padded with zeros) from eight of its examples, without u_max or guard.
    """
    n = max(3, law(name).min_order)
    x = x + [0.0] * (n - 3)
    ctrl = build_controller(law_params(name, n, random.Random(seed), tp=6.0, u_max=0.0,
                                       **{"guard.freeze_before": 0.0,
                                          "guard.switch_before": 0.0}))
    t = 5.999999999999999
    u = ctrl.compute(t, x).u
    ub = float(ctrl.compute_batch(t, np.array(x).reshape(-1, 1))[0])
    assert ub == u or (math.isnan(u) and math.isnan(ub)), (u, ub)


@FUZZ
@given(st.data())
def test_observer_step_with_bad_arguments_raises_only_value_error(data):
    obs = PrescribedTimeObserver([0.0, 0.0], [1.0, 0.0], 4.0, 3, [1.0, 1.0], [0.0, 0.0],
                                 freeze_before=0.05)
    d = data.draw
    _only_value_error(obs.step, d(_maybe(1.0)), d(_maybe(1e-3)), d(_maybe(0.0)), d(_maybe(0.0)),
                      d(_maybe(0.0)))
    _only_value_error(obs.reset, d(_maybe([1.0, 2.0])))
