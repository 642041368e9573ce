"""Plants of eq. (1): RK4 steps, disturbances, measurement noise."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from pt_core.plant import CanonicalPlant, Disturbance, MeasurementNoise


def _chain_exact(x0, u, dt):
    """Exact solution of x_i' = x_{i+1}, x_n' = u after dt: a polynomial in dt."""
    n = len(x0)
    out = np.empty(n)
    for i in range(n):
        out[i] = sum(x0[i + m] * dt ** m / math.factorial(m) for m in range(n - i)) \
            + u * dt ** (n - i) / math.factorial(n - i)
    return out


@pytest.mark.parametrize("n", [1, 2, 3, 4])
@pytest.mark.parametrize("substeps", [1, 3])
def test_rk4_exact_for_chain_up_to_order4(n, substeps, seed):
    """RK4 reproduces polynomials of degree <= 4 exactly: the chain's solution with constant
    u has degree n, so the step is exact up to round-off for n <= 4.
    """
    rng = np.random.default_rng(seed + n)
    plant = CanonicalPlant([0.0] * n, substeps=substeps)
    for _ in range(5):
        x0 = rng.uniform(-2, 2, n)
        u = float(rng.uniform(-3, 3))
        dt = float(rng.uniform(0.01, 2.0))
        np.testing.assert_allclose(plant.step(x0, u, 0.3, dt), _chain_exact(x0, u, dt),
                                   rtol=1e-14, atol=1e-14)   # measured 1.8e-15, 1.1e-15


def test_rk4_chain_order5_is_fourth_order(seed):
    """n = 5: degree-5 solution, so RK4 has a local error ~ dt^5 (halving dt: / 32)."""
    rng = np.random.default_rng(seed)
    plant = CanonicalPlant([0.0] * 5, substeps=1)
    x0 = rng.uniform(-1, 1, 5)
    errs = [np.max(np.abs(plant.step(x0, 0.7, 0.0, dt) - _chain_exact(x0, 0.7, dt)))
            for dt in (0.2, 0.1, 0.05)]
    assert errs[0] > 2e-7     # measured 1.9e-6: u dt^5 / 120 times RK4's constant, any x0
    r = np.array(errs[:-1]) / np.array(errs[1:])
    np.testing.assert_allclose(r, 32.0, rtol=2e-7)   # measured 2.1e-8: exactly dt^5, round-off


def _exact_linear(a, x0, u, dt, d=0.0):
    """x' = (J + e_n a^T) x + e_n (u + d), u, d constant: augmented matrix exponential."""
    n = len(a)
    A = np.eye(n, k=1)
    A[-1, :] += a
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[n - 1, n] = u + d
    return (expm(M * dt) @ np.append(x0, 1.0))[:n]


@pytest.mark.parametrize("n", [2, 3, 5])
def test_rk4_general_a_matches_expm_and_scipy(n, seed):
    from scipy.integrate import solve_ivp
    rng = np.random.default_rng(seed + n)
    a = rng.uniform(-2, 1, n)
    x0 = rng.uniform(-1, 1, n)
    u = 0.4
    dt = 1e-3
    plant = CanonicalPlant(a, substeps=4)
    x1 = plant.step(x0, u, 0.0, dt)
    # measured 2.7e-16, 2.2e-16 (round-off: the RK4 error at h = 2.5e-4 is ~1e-18)
    np.testing.assert_allclose(x1, _exact_linear(a, x0, u, dt), rtol=3e-15, atol=1e-15)
    # over a long horizon the sampled integration follows solve_ivp (DOP853)
    x = x0.copy()
    for k in range(1000):
        x = plant.step(x, u, k * dt, dt)
    sol = solve_ivp(lambda t, y: plant.rhs(t, y, u), (0, 1.0), x0, method="DOP853",
                    rtol=1e-12, atol=1e-14)
    # measured 4.6e-13 relative, 1.0e-13 absolute (DOP853 at rtol 1e-12)
    np.testing.assert_allclose(x, sol.y[:, -1], rtol=4e-12, atol=1e-12)
    # measured 2.3e-14 relative, 1.6e-15 absolute (1000 RK4 steps)
    np.testing.assert_allclose(x, _exact_linear(a, x0, u, 1.0), rtol=2e-13, atol=1e-14)


def test_rk4_fourth_order_convergence_general_a(seed):
    rng = np.random.default_rng(seed)
    a = np.array([-4.0, 1.0, -2.0])
    x0 = rng.uniform(-1, 1, 3)
    exact = _exact_linear(a, x0, 1.0, 0.5)
    errs = [np.max(np.abs(CanonicalPlant(a, substeps=s).step(x0, 1.0, 0.0, 0.5) - exact))
            for s in (8, 16, 32)]
    r = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((r > 14.5) & (r < 17.5)), r    # measured 17.2, 16.6 (2^4 = 16)


def test_rhs_batch_and_disturbance_enters_last_equation(seed):
    rng = np.random.default_rng(seed)
    a = [0.5, -0.3]
    plant = CanonicalPlant(a, disturbance=Disturbance("example3"))
    x = rng.uniform(-1, 1, 2)
    t = 0.7
    dx = plant.rhs(t, x, 0.2)
    F = 0.03 * x[0] + 0.01 * math.sin(x[1]) + 0.02 * math.sin(2 * t)
    np.testing.assert_allclose(dx, [x[1], 0.5 * x[0] - 0.3 * x[1] + 0.2 + F],
                               rtol=1e-15)                      # measured 2.8e-16
    X = rng.uniform(-1, 1, (2, 4))
    U = rng.uniform(-1, 1, 4)
    DX = plant.rhs(t, X, U)
    for j in range(4):
        np.testing.assert_allclose(DX[:, j], plant.rhs(t, X[:, j], U[j]),
                                   rtol=1e-15)                  # measured: identical
    Xs = plant.step(X, U, t, 1e-3)
    for j in range(4):
        np.testing.assert_allclose(Xs[:, j], plant.step(X[:, j], U[j], t, 1e-3),
                                   rtol=1e-15)                  # measured: identical


def test_example3_disturbance_formula_and_bound(seed):
    """F = 0.03 x1 + 0.01 sin(x2) + 0.02 sin(2t), and |F| <= dbar = 0.03 (|x1| + 1)
    (Theorem 3's condition, a bound on |F|).
    """
    rng = np.random.default_rng(seed)
    d = Disturbance("example3")
    for _ in range(200):
        x = rng.uniform(-10, 10, 2)
        t = float(rng.uniform(0, 20))
        F = d(t, x)
        assert F == pytest.approx(0.03 * x[0] + 0.01 * np.sin(x[1]) + 0.02 * np.sin(2 * t),
                                  rel=1e-15, abs=1e-18)         # measured: identical
        assert abs(F) <= 0.03 * (abs(x[0]) + 1.0)
    with pytest.raises(ValueError, match="disturbance.type"):
        Disturbance("example3", n=1)
    with pytest.raises(ValueError, match="disturbance.type"):
        Disturbance("gust")


def test_sinusoids_deterministic_from_seed():
    amps, freqs = [0.1, 0.05], [1.0, 7.0]
    d1 = Disturbance("sinusoids", amps, freqs, phases=None, seed=42)
    d2 = Disturbance("sinusoids", amps, freqs, phases=None, seed=42)
    d3 = Disturbance("sinusoids", amps, freqs, phases=None, seed=43)
    np.testing.assert_array_equal(d1.phases, d2.phases)
    assert not np.allclose(d1.phases, d3.phases)
    assert np.all((d1.phases >= 0) & (d1.phases < 2 * np.pi))
    for t in (0.0, 0.3, 12.0):
        expect = sum(A * math.sin(w * t + p) for A, w, p in zip(amps, freqs, d1.phases))
        # measured: identical; numpy's (SIMD) sin may differ from libm's by a few ulp
        assert d1(t, None) == pytest.approx(expect, rel=1e-14, abs=1e-16)
        assert d1(t, None) == d2(t, None)
    fixed = Disturbance("sinusoids", [0.2], [3.0], phases=[0.5])
    assert fixed(1.0, None) == pytest.approx(0.2 * math.sin(3.5), rel=1e-14)   # measured: same
    with pytest.raises(ValueError, match="disturbance.amplitudes"):
        Disturbance("sinusoids", [], [])
    with pytest.raises(ValueError, match="disturbance.frequencies"):
        Disturbance("sinusoids", [0.1, 0.2], [1.0])
    with pytest.raises(ValueError, match="disturbance.phases"):
        Disturbance("sinusoids", [0.1], [1.0], phases=[0.1, 0.2])


def test_gaussian_noise_deterministic_per_seed_and_sample():
    n1 = MeasurementNoise("gaussian", std=0.5, seed=7)
    n2 = MeasurementNoise("gaussian", std=0.5, seed=7)
    n3 = MeasurementNoise("gaussian", std=0.5, seed=8)
    ks = list(range(2000))
    forward = [n1.at(k, 0.0) for k in ks]
    backward = [n2.at(k, 123.0) for k in reversed(ks)][::-1]   # call order and t do not matter
    assert forward == backward
    assert forward != [n3.at(k, 0.0) for k in ks]
    assert len(set(forward[:100])) == 100
    v = np.array(forward)
    assert abs(v.mean()) < 4 * 0.5 / math.sqrt(v.size)    # 4 sigma: measured 0.0076 < 0.045
    assert v.std() == pytest.approx(0.5, rel=0.08)        # measured 1.8 % (sigma: 1.6 %)
    unit = MeasurementNoise("gaussian", std=1.0, seed=7)
    assert unit.at(5, 0.0) * 0.5 == pytest.approx(n1.at(5, 0.0), rel=1e-15)   # measured: identical
    with pytest.raises(ValueError, match="gaussian"):
        n1.continuous(0.0)
    with pytest.raises(ValueError, match="noise.std"):
        MeasurementNoise("gaussian", std=-1.0)
    with pytest.raises(ValueError, match="noise.seed"):
        MeasurementNoise("gaussian", std=1.0, seed=-1)


def test_sine_noise_and_output():
    noise = MeasurementNoise("sine", amplitude=0.001, frequency=3.0)
    plant = CanonicalPlant([0.0, 0.0], c=[1.0, 0.5], noise=noise)
    x = np.array([2.0, -1.0])
    # measured: identical (numpy's sin against math.sin: a few ulp allowed)
    assert plant.output(x, 4, 0.25) == pytest.approx(2.0 - 0.5 + 0.001 * math.sin(0.75), rel=1e-14)
    assert noise.continuous(0.25) == pytest.approx(0.001 * math.sin(0.75), rel=1e-14)
    assert MeasurementNoise().at(3, 1.0) == 0.0


def test_plant_parameter_rules():
    with pytest.raises(ValueError, match="system.c"):
        CanonicalPlant([0.0, 0.0], c=[1.0])
    with pytest.raises(ValueError, match="system.c"):
        CanonicalPlant([0.0, 0.0], c=[0.0, 0.0])
    with pytest.raises(ValueError, match="system.a"):
        CanonicalPlant([])
    with pytest.raises(ValueError, match="plant.substeps"):
        CanonicalPlant([0.0], substeps=0)
    assert list(CanonicalPlant([0.0, 0.0, 0.0]).c) == [1.0, 0.0, 0.0]


_DISTURBANCES = [
    Disturbance(),
    Disturbance("example3"),
    Disturbance("sinusoids", amplitudes=[0.2, 0.05, 0.01], frequencies=[1.0, 7.0, 30.0], seed=3),
]


@pytest.mark.parametrize("n,dist", [(n, d) for n in (1, 2, 3, 6) for d in range(3)
                                    if not (n == 1 and _DISTURBANCES[d].model == "example3")])
def test_one_state_fast_path_matches_the_numpy_batch_path(n, dist, seed):
    """step() of one state runs on plain floats, of a batch on numpy: two implementations of
    the same RK4 that must agree to round-off for any a, disturbance and substeps
    (example3 needs n >= 2).
    """
    d = _DISTURBANCES[dist]
    rng = np.random.default_rng(seed + 10 * n + dist)
    for substeps in (1, 4):
        plant = CanonicalPlant(rng.uniform(-2, 1, n), disturbance=d, substeps=substeps)
        for _ in range(5):
            x0 = rng.uniform(-2, 2, n)
            u = float(rng.uniform(-3, 3))
            t0 = float(rng.uniform(0, 5))
            fast = plant.step(x0, u, t0, 1e-2)
            batch = plant.step(x0[:, None], u, t0, 1e-2)[:, 0]
            assert isinstance(fast, np.ndarray) and fast.shape == (n,)
            # measured: identical here; math.sin and numpy's SIMD sin may differ by a few ulp
            np.testing.assert_allclose(fast, batch, rtol=1e-14, atol=1e-15)


def test_fast_path_is_bit_identical_for_the_chain(seed):
    """With a = 0 and no disturbance both paths do the very same IEEE operations."""
    rng = np.random.default_rng(seed)
    plant = CanonicalPlant([0.0, 0.0, 0.0], substeps=4)
    for _ in range(20):
        x0 = rng.uniform(-2, 2, 3)
        u = float(rng.uniform(-3, 3))
        assert np.array_equal(plant.step(x0, u, 0.25, 1e-3),
                              plant.step(x0[:, None], u, 0.25, 1e-3)[:, 0])


# ----------------------------------------------------------------- time-varying input

class _Ramp(Disturbance):
    """d(x, t) = slope * t: a ramp entering the last equation (test-only, like the shipped
    models it provides both the numpy and the plain-float evaluation).
    """

    def __init__(self, slope: float) -> None:
        super().__init__("sinusoids", [0.0], [0.0], [0.0])   # any model but "none"
        self.slope = slope

    def __call__(self, t, x):
        return self.slope * t

    def scalar(self, t, x):
        return self.slope * t


_AMPS, _FREQS, _PHASES = [0.8, 0.3], [3.0, 11.0], [0.4, 1.7]
_TIME_VARYING = {
    "sinusoids": (lambda: Disturbance("sinusoids", _AMPS, _FREQS, _PHASES),
                  lambda t: sum(A * math.sin(w * t + p)
                                for A, w, p in zip(_AMPS, _FREQS, _PHASES))),
    "ramp": (lambda: _Ramp(1.3), lambda t: 1.3 * t),
}
_A_TV = np.array([-4.0, 1.0, -2.0])


def _solve_ivp_reference(a, d_of_t, x0, u, t0, t1):
    """x_i' = x_{i+1}, x_n' = a.x + u + d(t), written out here (not the plant's rhs),
    integrated by DOP853 at rtol 1e-11.
    """
    from scipy.integrate import solve_ivp

    def f(t, x):
        return np.append(x[1:], a @ x + u + d_of_t(t))
    sol = solve_ivp(f, (t0, t1), x0, method="DOP853", rtol=1e-11, atol=1e-14)
    assert sol.success
    return sol.y[:, -1]


@pytest.mark.parametrize("path", ["one_state_floats", "batch"])
@pytest.mark.parametrize("model", sorted(_TIME_VARYING))
def test_rk4_with_time_varying_disturbance_is_fourth_order_against_solve_ivp(model, path):
    """The stage times matter once the input varies in time: with d = sum A sin(w t + phi)
    or d = c t the step over [t0, t0 + dt] must follow solve_ivp with RK4's 4th order
    (error / 16 per halving of the sub-step) on both code paths.  A stage taken at the
    wrong time (e.g. k4 at t + h/2) drops the error to 2nd order and leaves a 1e-4 error
    at 8 sub-steps.
    """
    make_d, d_of_t = _TIME_VARYING[model]
    X0 = np.array([[0.5, -1.0, 1.5], [-0.3, 0.2, 0.0], [0.8, 0.4, -1.0]])   # (n, N)
    U = np.array([0.7, -1.2, 0.0])
    t0, dt = 0.37, 0.5
    ref = np.column_stack([_solve_ivp_reference(_A_TV, d_of_t, X0[:, j], U[j], t0, t0 + dt)
                           for j in range(X0.shape[1])])
    errs = []
    for substeps in (8, 16, 32):
        plant = CanonicalPlant(_A_TV, disturbance=make_d(), substeps=substeps)
        if path == "batch":
            got = plant.step(X0, U, t0, dt)
            assert got.shape == X0.shape
            errs.append(np.max(np.abs(got - ref)))
        else:
            errs.append(max(np.max(np.abs(plant.step(X0[:, j], float(U[j]), t0, dt) - ref[:, j]))
                            for j in range(X0.shape[1])))
    ratios = np.array(errs[:-1]) / np.array(errs[1:])
    assert np.all((ratios > 14.5) & (ratios < 18.5)), ratios   # measured 16.4-17.2
    assert errs[0] < 1e-5    # measured 3.0e-6 (sinusoids), 3.4e-6 (ramp)
    assert errs[-1] < 3e-8   # measured 1.1e-8, 1.2e-8 (reference: rtol 1e-11)
