"""Shared fixtures of the pt_core test suite.

* paths of the shipped ROS parameter files (``src/pt_bringup/config``);
* fixed seeds (every random draw in the suite is reproducible);
* ``make_cfg``: build a state-feedback :class:`ClosedLoopConfig` in code;
* ``law_params``: the parameters of any law of the registry, drawn from its
  :attr:`~pt_core.control.LawSpec.example` (the fuzz and guard tests loop over the registry);
* ``mp_ref``: an independent high-precision (mpmath) evaluation of the
  recursion (7)-(8) of Theorem 1 by nested central differences along the
  polynomial flow of the chain of integrators.  It shares no code with
  :mod:`pt_core.jet` (no jets, no Riccati identity, h from its definition (2)).

No core test is conditional: the test dependencies (sympy, mpmath, hypothesis) are
installed by the bootstrap (``requirements-python.txt``) and imported plainly, and a
missing shipped parameter file or a broken observer module is a failure.
"""

from __future__ import annotations

import copy
import os
import random
from pathlib import Path

import mpmath
import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
REPO = HERE.parents[2]
CONFIG_DIR = REPO / "src" / "pt_bringup" / "config"

#: Base seed of every random draw in the suite (override: PT_CORE_TEST_SEED=...).
SEED = int(os.environ.get("PT_CORE_TEST_SEED", "20240611"))


def config_path(name: str) -> str:
    """Absolute path of a shipped parameter file, e.g. ``config_path('example1_ntv')``."""
    p = CONFIG_DIR / f"{name}.yaml"
    assert p.is_file(), f"shipped parameter file {p} is missing"
    return str(p)


@pytest.fixture(scope="session")
def config_dir() -> Path:
    """Directory of the shipped parameter files."""
    assert CONFIG_DIR.is_dir(), f"{CONFIG_DIR} is missing"
    return CONFIG_DIR


@pytest.fixture(scope="session")
def example_path():
    """``example_path('example1_ntv')`` -> absolute path of the shipped YAML file."""
    return config_path


@pytest.fixture
def rng() -> np.random.Generator:
    """A fresh generator with the suite's seed (same draws in every test run)."""
    return np.random.default_rng(SEED)


@pytest.fixture(scope="session")
def seed() -> int:
    return SEED


# --------------------------------------------------------------------------- configs

def _common(n: int, rate_hz: float, a=None) -> dict:
    return {"order": n,
            "system.a": [float(v) for v in (a if a is not None else [0.0] * n)],
            "system.c": [1.0] + [0.0] * (n - 1),
            "rate_hz": float(rate_hz)}


def make_state_feedback_cfg(n: int, x0, controller: dict, rate_hz: float = 1000.0,
                            duration: float = 10.0, a=None, plant: dict | None = None):
    """A state-feedback :class:`ClosedLoopConfig` built with ``from_sections``."""
    from pt_core.config import ClosedLoopConfig
    com = _common(n, rate_hz, a)
    ctrl = {**com, "feedback": "state"}
    ctrl.update(controller)
    pl = {**com, "x0": [float(v) for v in x0], "duration": float(duration)}
    pl.update(plant or {})
    return ClosedLoopConfig.from_sections({"plant": pl, "observer": dict(com), "controller": ctrl})


def with_rate(cfg, rate_hz: float):
    """Copy of ``cfg`` at another sample rate (all three nodes)."""
    c = copy.deepcopy(cfg)
    for node in (c.plant, c.observer, c.controller):
        node["rate_hz"] = float(rate_hz)
    return c


@pytest.fixture(scope="session")
def make_cfg():
    return make_state_feedback_cfg


@pytest.fixture(scope="session")
def rate_variant():
    return with_rate


# --------------------------------------------------------------------------- laws

def draw_law_params(name: str, n: int, rnd: random.Random, **fixed) -> dict:
    """The controller's resolved parameters for the law ``name`` of the registry at order n.

    The law's own parameters come from its :attr:`~pt_core.control.LawSpec.example`; tp
    (0.1-100 s), u_max (0 or 1e-3-1e3), the guard (each 0 or up to tp / 2) and system.a
    (entries in [-10, 10]) are drawn here for every law alike; ``fixed`` (dotted names as
    keywords through a dict) is applied last.
    """
    from pt_core.control import log_uniform
    from pt_core.nodes import resolve_params
    from pt_core.registry import law

    tp = fixed.get("tp", log_uniform(rnd, 0.1, 100.0))
    p = {"law": name, "order": n, "tp": tp,
         "system.a": [rnd.uniform(-10.0, 10.0) for _ in range(n)],
         "u_max": rnd.choice((0.0, log_uniform(rnd, 1e-3, 1e3))),
         "guard.freeze_before": rnd.choice((0.0, rnd.uniform(1e-6, 0.5) * tp)),
         "guard.switch_before": rnd.choice((0.0, rnd.uniform(1e-6, 0.5) * tp))}
    p.update(law(name).example(n, rnd))
    p.update(fixed)
    return resolve_params("controller", p)


@pytest.fixture(scope="session")
def law_params():
    """``law_params(name, n, rnd, **fixed)`` -> :func:`draw_law_params`."""
    return draw_law_params


# --------------------------------------------------------------------------- mpmath reference

class MPReference:
    """Recursion (7)-(8) in mpmath, by nested central differences.

    ``phis(t, x)`` returns ``[phi_1, .., phi_m]`` (mpf) for the state ``x``
    (length n) at time t, with mu = 1/(tp - t) (r = 1) or 1 (r = 0).  The total
    derivative of phi_{i-1} along x_j' = x_{j+1} is taken as
    d/ds phi_{i-1}(t + s, X(s)) at s = 0, where X_j(s) = sum_m x_{j+m} s^m / m!
    is the exact flow of the chain with x_n' = 0 (phi_{i-1} depends on x_1..x_{i-1}
    only, so the derivatives used never involve u).
    """

    def __init__(self, n: int, r: int, k, a, b, tp, dps: int | None = None,
                 step: str = "1e-12"):
        # n - 1 nested differences with step 1e-12 amplify round-off by 1e12^(n-1)
        dps = dps if dps is not None else max(80, 30 + 12 * n)
        mp = self.mp = mpmath
        with mp.workdps(dps):
            self.n, self.r = n, r
            self.k, self.a, self.b, self.tp = (mp.mpf(str(v)) if not isinstance(v, mp.mpf)
                                               else v for v in (k, a, b, tp))
            self.step = mp.mpf(step)
        self.dps = dps

    def h(self, x):
        mp = self.mp
        return (mp.exp(self.a * x) - mp.exp(-self.b * x)) / (
            self.a * mp.exp(self.a * x) + self.b * mp.exp(-self.b * x))

    def gain(self, t):
        return self.k / (self.tp - t) if self.r == 1 else self.k

    def flow(self, x, s):
        mp = self.mp
        n = len(x)
        return [mp.fsum(x[j + m] * s ** m / mp.factorial(m) for m in range(n - j))
                for j in range(n)]

    def _phis(self, t, x, upto):
        """[phi_1..phi_upto] and [z_1..z_upto]."""
        if upto == 0:
            return [], []
        phis, zs = self._phis(t, x, upto - 1)
        i = upto
        z_i = x[i - 1] + (phis[-1] if i > 1 else 0)
        if i == 1:
            phi = self.gain(t) * self.h(z_i)
        else:
            hs = self.step
            fp = self._phis(t + hs, self.flow(x, hs), i - 1)[0][-1]
            fm = self._phis(t - hs, self.flow(x, -hs), i - 1)[0][-1]
            dphi = (fp - fm) / (2 * hs)
            phi = zs[-1] + dphi + self.gain(t) * self.h(z_i)
        return phis + [phi], zs + [z_i]

    def evaluate(self, t, x):
        """(z_1..z_n, phi_1..phi_n, dphi_{n-1}) as mpf lists / value."""
        mp = self.mp
        with mp.workdps(self.dps):
            t = mp.mpf(t)
            x = [mp.mpf(v) for v in x]
            phis, zs = self._phis(t, x, self.n)
            if self.n == 1:
                dphi = mp.mpf(0)
            else:
                hs = self.step
                fp = self._phis(t + hs, self.flow(x, hs), self.n - 1)[0][-1]
                fm = self._phis(t - hs, self.flow(x, -hs), self.n - 1)[0][-1]
                dphi = (fp - fm) / (2 * hs)
            return zs, phis, dphi


@pytest.fixture(scope="session")
def mp_ref():
    """``mp_ref(n, r, k, a, b, tp)`` -> :class:`MPReference`."""
    return MPReference


os.environ.setdefault("MPLBACKEND", "Agg")


# --------------------------------------------------------------------------- Lemma 1

class Lemma1:
    """The bound of Lemma 1 applied to W = ||z|| / sqrt(n) with k' = k / n (Theorem 1 proof).

    e^{aW} - e^{-bW} <= C1 (tp - t)^{k'},  C1 = (e^{aW0} - e^{-bW0}) / tp^{k'}.
    """

    @staticmethod
    def g(W, a, b):
        return np.exp(a * W) - np.exp(-b * W)

    @staticmethod
    def rhs(t, W0, a, b, kp, tp):
        """C1 (tp - t)^{k'} (vectorised in t)."""
        t = np.asarray(t, dtype=float)
        return Lemma1.g(W0, a, b) * (1.0 - t / tp) ** kp

    @staticmethod
    def W_bound(t, W0, a, b, kp, tp):
        """The largest W allowed by the bound at time t (inverse of g, which is increasing).

        Uses log-space for large W0 (e^{aW0} overflows beyond aW0 ~ 700).
        """
        from scipy.optimize import brentq
        out = []
        for ti in np.atleast_1d(np.asarray(t, dtype=float)):
            # log of the right-hand side
            lr = (a * W0 + np.log1p(-np.exp(-(a + b) * W0))) + kp * np.log1p(-ti / tp) \
                if W0 > 0 else -np.inf
            if not np.isfinite(lr):
                out.append(0.0)
                continue

            def f(W):
                return (a * W + np.log(-np.expm1(-(a + b) * W))) - lr if W > 0 else -np.inf
            hi = max(W0, 1.0)
            while f(hi) < 0:
                hi *= 2
            lo = hi
            while f(lo) > 0 and lo > 1e-300:
                lo /= 2
            out.append(brentq(f, lo, hi, xtol=1e-300, rtol=1e-14) if f(lo) < 0 else lo)
        return np.array(out)

    @staticmethod
    def rest_to(W_target, W0, a, b, kp, tp):
        """tp - t for the first t at which the bound guarantees W <= W_target (closed form)."""
        if W_target >= W0:
            return float(tp)
        # (1 - t/tp)^{k'} = g(W_target) / g(W0), in log space
        lg0 = a * W0 + np.log(-np.expm1(-(a + b) * W0))
        lgt = np.log(Lemma1.g(W_target, a, b))
        return float(tp * np.exp((lgt - lg0) / kp))

    @staticmethod
    def time_to(W_target, W0, a, b, kp, tp):
        """First t at which the bound guarantees W <= W_target."""
        return float(tp - Lemma1.rest_to(W_target, W0, a, b, kp, tp))


@pytest.fixture(scope="session")
def lemma1():
    return Lemma1
