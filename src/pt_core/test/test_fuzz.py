"""Property-based fuzzing of pt_core's public API (issue: reliability).

Random orders 1..8, gains, shapes of h, states over 300+ decades of magnitude and sample
times around the singular time tp (just below, at, after, +-inf, 1e9), for every law (NTV
r = 0 and 1, sliding mode, linear, Song 2017), the observer step, the plant step and h:

* valid input never gives a non-finite output;
* invalid input (configuration values of any type, states of the wrong length, NaN) raises
  nothing but ``ValueError``.

"Valid" is the documented domain: parameters that the constructors accept, states with
|x_i| <= 10^(200/n) for the bounded-h laws (NTV, SMC: phi_n is a polynomial of degree up to
n - 1 in x times bounded derivatives of h, so the true value of u itself exceeds 1e308 beyond
that, e.g. x2 = -1e62 at n = 6 gives u = -inf) and |x_i| <= 1e6 for the linear laws (their
u grows like mu^n |x|; a sampled loop never reaches such states), for the observer step
|u|, |y| <= 1e6 with the guard that README and docs/observer.md require
(``freeze_before >= rate_factor * dt / substeps``); for the plant step |x|, |u| <= 1e6,
|a_i| <= 10, dt <= 0.01.  Derandomized, so every run draws the same examples.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from pt_core.baselines import LinearStateFeedback, Song2017, ntv_linear_limit_gains
from pt_core.config import build_controller
from pt_core.hfunc import h_and_dh, h_scalar
from pt_core.ntv import NTVStateFeedback
from pt_core.observer import PrescribedTimeObserver
from pt_core.observer_gains import frozen_rate_factor
from pt_core.nodes import resolve_params
from pt_core.plant import CanonicalPlant, Disturbance, MeasurementNoise
from pt_core.smc import PTSlidingMode

FUZZ = settings(max_examples=300, deadline=None, database=None, derandomize=True,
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


@st.composite
def guard(draw, tp: float):
    fb = draw(st.one_of(st.just(0.0), st.floats(1e-6, 0.5).map(lambda f: f * tp)))
    sb = draw(st.one_of(st.just(0.0), st.floats(1e-6, 0.5).map(lambda f: f * tp)))
    return {"freeze_before": fb, "switch_before": sb}


@st.composite
def ntv_laws(draw):
    n = draw(orders)
    r = draw(st.sampled_from([0, 1]))
    tp = draw(log_uniform(0.1, 100.0))
    k = draw(st.floats(n + 1e-3, 100.0) if r == 1 else log_uniform(1e-3, 100.0))
    ha, hb = draw(h_shape())
    return NTVStateFeedback(n, draw(st.lists(st.floats(-10, 10), min_size=n, max_size=n)), k,
                            ha, hb, r=r, tp=tp, k_post=draw(log_uniform(1e-3, 100.0)),
                            u_max=draw(st.one_of(st.just(0.0), log_uniform(1e-3, 1e3))),
                            **draw(guard(tp))), tp


@st.composite
def smc_laws(draw):
    n = draw(orders)
    tp = draw(log_uniform(0.1, 100.0))
    ha, hb = draw(h_shape())
    return PTSlidingMode(n, tp, draw(st.floats(n + 1e-3, 100.0)), ha, hb,
                         draw(st.lists(st.floats(0.0, 10.0), min_size=n + 1, max_size=n + 1)),
                         # l_1 + l_2 s + ... + s^(n-1): ascending order
                         draw(hurwitz(n - 1))[::-1] if n > 1 else [],
                         boundary_layer=draw(st.one_of(st.just(0.0), st.floats(1e-4, 1.0))),
                         u_max=draw(st.one_of(st.just(0.0), log_uniform(1e-3, 1e3))),
                         **draw(guard(tp))), tp


@st.composite
def linear_laws(draw):
    n = draw(orders)
    gains = draw(st.one_of(
        st.lists(st.floats(-1e3, 1e3), min_size=n, max_size=n),
        log_uniform(1e-3, 10.0).map(lambda k: ntv_linear_limit_gains(n, k).tolist())))
    return LinearStateFeedback(gains, u_max=draw(st.one_of(st.just(0.0),
                                                           log_uniform(1e-3, 1e3)))), 1.0


@st.composite
def song_laws(draw):
    n = draw(st.integers(2, 8))
    tp = draw(log_uniform(0.1, 100.0))
    return Song2017(n, tp, draw(log_uniform(1e-3, 100.0)),
                    draw(st.lists(st.floats(0.01, 10.0), min_size=n - 1, max_size=n - 1)),
                    reading=draw(st.sampled_from(["corrected", "printed"])),
                    u_max=draw(st.one_of(st.just(0.0), log_uniform(1e-3, 1e3))),
                    **draw(guard(tp))), tp


def _check_law(data, law_and_tp, max_exp: int | None) -> None:
    """``max_exp`` None: |x_i| <= 10^(200 / n) (see the module docstring)."""
    law, tp = law_and_tp
    x = data.draw(states(law.n, max_exp if max_exp is not None else 200 // law.n))
    for t in data.draw(st.lists(times(tp), min_size=1, max_size=6)):
        out = law.compute(t, x)
        assert all(math.isfinite(v) for v in out), (t, x, out)
        assert out.phase in (0, 1, 2)
        if law.u_max > 0.0:
            assert abs(out.u) <= law.u_max and out.saturated == (abs(out.u_raw) > law.u_max)
        ub = law.compute_batch(t, np.array(x, dtype=float).reshape(-1, 1))
        assert np.all(np.isfinite(ub)), (t, x, ub)


@FUZZ
@given(st.data(), ntv_laws())
def test_ntv_law_finite_for_any_state_and_time(data, law):
    _check_law(data, law, None)


@FUZZ
@given(st.data(), smc_laws())
def test_sliding_mode_law_finite_for_any_state_and_time(data, law):
    _check_law(data, law, None)


@FUZZ
@given(st.data(), linear_laws())
def test_linear_law_finite_for_any_state(data, law):
    _check_law(data, law, 6)


@FUZZ
@given(st.data(), song_laws())
def test_song2017_law_finite_for_any_state_and_time(data, law):
    _check_law(data, law, 6)


@FUZZ
@given(st.data(), st.sampled_from(["ntv", "smc", "linear", "song2017"]), orders)
def test_built_controllers_finite_around_tp(data, law, n):
    """The controllers the nodes build (default parameters of each law, the shipped guard)."""
    assume(law != "song2017" or n >= 2)
    tp = data.draw(log_uniform(0.1, 100.0))
    p = {"order": n, "law": law, "tp": tp, "guard.freeze_before": 0.0}
    if law in ("ntv", "smc"):
        p[f"{law}.k"] = float(n + 1)
    ctrl = build_controller(resolve_params("controller", p))
    x = data.draw(states(n, 6))
    for t in data.draw(st.lists(times(tp), min_size=1, max_size=6)):
        assert all(math.isfinite(v) for v in ctrl.compute(t, x))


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


@FUZZ
@given(st.data())
def test_law_constructors_raise_only_value_error(data):
    d = data.draw
    n = 3
    _only_value_error(NTVStateFeedback, d(_maybe(n)), d(_maybe([0.0] * n)), d(_maybe(6.0)),
                      d(_maybe(1.0)), d(_maybe(1.0)), r=d(_maybe(1)), tp=d(_maybe(6.0)),
                      k_post=d(_maybe(1.0)), switch_before=d(_maybe(0.0)),
                      freeze_before=d(_maybe(0.01)), u_max=d(_maybe(0.0)))
    _only_value_error(PTSlidingMode, d(_maybe(n)), d(_maybe(2.0)), d(_maybe(4.0)),
                      d(_maybe(1.0)), d(_maybe(1.0)), d(_maybe([0.1] * (n + 1))),
                      d(_maybe([2.0, 1.0])), boundary_layer=d(_maybe(0.0)),
                      u_max=d(_maybe(0.0)), freeze_before=d(_maybe(0.0)))
    _only_value_error(LinearStateFeedback, d(_maybe([1.0, 2.0, 3.0])), u_max=d(_maybe(0.0)))
    _only_value_error(Song2017, d(_maybe(n)), d(_maybe(6.2)), d(_maybe(1.0)),
                      d(_maybe([0.6, 0.6])), reading=d(_maybe("corrected")),
                      freeze_before=d(_maybe(1.0)))
    _only_value_error(ntv_linear_limit_gains, d(_maybe(n)), d(_maybe(0.5)))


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


@FUZZ
@given(st.dictionaries(st.sampled_from(["order", "law", "tp", "u_max", "ntv.k", "ntv.r",
                                        "ntv.h_a", "ntv.h_b", "smc.dbar", "smc.l",
                                        "linear.gains", "song2017.gains",
                                        "guard.freeze_before", "guard.switch_before",
                                        "system.a"]), junk, max_size=4))
def test_build_controller_from_any_parameters_raises_only_value_error(overrides):
    law = _only_value_error(lambda: build_controller(resolve_params("controller", overrides)))
    if law is not None:
        out = law.compute(1.0, [0.1] * law.n)
        assert all(math.isfinite(v) for v in out)


def _bad_state_laws(n: int) -> dict:
    return {"ntv1": lambda: NTVStateFeedback(n, [0.0] * n, 6.0, 1.0, 1.0, tp=6.0),
            "ntv0": lambda: NTVStateFeedback(n, [0.0] * n, 0.5, 1.0, 1.0, r=0),
            "smc": lambda: PTSlidingMode(n, 6.0, 4.0, 1.0, 1.0, [0.1] * (n + 1)),
            "linear": lambda: LinearStateFeedback([1.0, 2.0, 3.0]),
            "song2017": lambda: Song2017(n, 6.0, 1.0, [0.6, 0.6])}


@FUZZ
@given(st.data(), st.sampled_from(["ntv1", "ntv0", "smc", "linear", "song2017"]))
def test_compute_with_a_bad_state_raises_only_value_error(data, which):
    """Wrong length, NaN, Inf in x, NaN t: ValueError or some output, never another error."""
    n = 3
    law = _bad_state_laws(n)[which]()
    x = data.draw(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=6))
    t = data.draw(st.one_of(times(6.0), st.just(math.nan)))
    for call in (lambda: law.compute(t, x),
                 lambda: law.compute_batch(t, np.array(x, dtype=float).reshape(-1, 1))):
        try:
            call()
        except ValueError:
            pass
    if len(x) != n:          # a wrong length is always reported
        with pytest.raises(ValueError):
            law.compute(t, x)


@pytest.mark.filterwarnings("error::RuntimeWarning")   # also those of generated code
@pytest.mark.parametrize("which", ["ntv1", "ntv0", "smc", "linear", "song2017"])
@pytest.mark.parametrize("x", [[0.0, 0.0, 1.3871089003567252e269], [1e300, -1e300, 1e300],
                               [math.inf, 0.0, math.nan]])
def test_a_huge_state_just_before_tp_gives_the_same_output_in_batch(which, x):
    """Found by the fuzz test above in runs of the whole suite: the batch Song 2017 law
    warned (an error here) on overflow where the scalar law returns -inf, and the batch NTV
    chain warned too.  Both forms give the same u, finite or not, and no warning.
    """
    law = _bad_state_laws(3)[which]()
    t = 5.999999999999999
    u = law.compute(t, x).u
    ub = float(law.compute_batch(t, np.array(x).reshape(-1, 1))[0])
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
