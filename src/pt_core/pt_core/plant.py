"""Plants in canonical form (eq. 1) with disturbances and measurement noise.

.. math::

    \\dot x = (J_n + \\mathcal{L}_n(a)) x + B(u + d(x, t)),\\qquad y = c\\cdot x + \\eta(t)

i.e. :math:`\\dot x_i = x_{i+1}` (i < n), :math:`\\dot x_n = a\\cdot x + u + d(x, t)`.
The plant is integrated between samples with classic RK4 sub-steps and the
control held (zero-order hold), exactly as the ROS plant node does: both call
:meth:`CanonicalPlant.step`.  Everything is deterministic given the seeds.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .params import ORDER, SYSTEM_A, SYSTEM_C, ParamSpec, per_state, zeros

__all__ = ["Disturbance", "MeasurementNoise", "CanonicalPlant", "DISTURBANCE_TYPES", "NOISE_TYPES",
           "PARAMS"]

DISTURBANCE_TYPES = ("none", "example3", "sinusoids")
NOISE_TYPES = ("none", "sine", "gaussian")
SEED_MAX = 2**31 - 1

X0 = ParamSpec("x0", "double_array", zeros, "Initial state x(0) of each episode (length n).",
               length=per_state, length_text="order n")
SUBSTEPS = ParamSpec("substeps", "int", 4, "RK4 sub-steps per sample period.", lo=1, hi=10000)
D_TYPE = ParamSpec("disturbance.type", "string", "none",
                   "Matched disturbance d(x, t): none | example3 (Ex. 3's F) | sinusoids.",
                   choices=DISTURBANCE_TYPES)
D_AMPLITUDES = ParamSpec("disturbance.amplitudes", "double_array", [0.0],
                         "Amplitudes A_j of sum_j A_j sin(w_j t + phi_j).")
D_FREQUENCIES = ParamSpec("disturbance.frequencies", "double_array", [0.0],
                          "Frequencies w_j (rad/s) of the sinusoids.")
D_PHASES = ParamSpec("disturbance.phases", "double_array", [0.0],
                     "Phases phi_j (rad); ignored when disturbance.seed > 0 (phases drawn from "
                     "the seed).")
D_SEED = ParamSpec("disturbance.seed", "int", 0,
                   "0: use disturbance.phases; > 0: draw the phases uniformly in [0, 2 pi) from "
                   "this seed.", lo=0, hi=SEED_MAX)
N_TYPE = ParamSpec("noise.type", "string", "none",
                   "Output noise eta: none | sine (amplitude sin(frequency t + phase)) | gaussian.",
                   choices=NOISE_TYPES)
N_AMPLITUDE = ParamSpec("noise.amplitude", "double", 0.0, "Amplitude of the sine noise.")
N_FREQUENCY = ParamSpec("noise.frequency", "double", 0.0, "Frequency (rad/s) of the sine noise.")
N_PHASE = ParamSpec("noise.phase", "double", 0.0, "Phase (rad) of the sine noise.")
N_STD = ParamSpec("noise.std", "double", 0.0, "Standard deviation of the gaussian noise.",
                  lo=0.0, hi=1e9)
N_SEED = ParamSpec("noise.seed", "int", 0, "Seed of the gaussian noise (per sample).",
                   lo=0, hi=SEED_MAX)
#: The plant's own parameters (the plant node adds the common ones and its loop settings).
PARAMS = (X0, SUBSTEPS, D_TYPE, D_AMPLITUDES, D_FREQUENCIES, D_PHASES, D_SEED,
          N_TYPE, N_AMPLITUDE, N_FREQUENCY, N_PHASE, N_STD, N_SEED)


class Disturbance:
    """Matched disturbance d(x, t) entering the last equation.

    Parameters
    ----------
    model : {"none", "example3", "sinusoids"}
        ``example3`` is the paper's F = 0.03 x1 + 0.01 sin(x2) + 0.02 sin(2t)
        (Example 3, needs n >= 2); ``sinusoids`` is
        sum_j A_j sin(w_j t + phi_j).
    amplitudes, frequencies, phases : sequence of float
        For ``sinusoids``; frequencies in rad/s.  ``phases=None`` draws them
        uniformly in [0, 2 pi) from ``seed``.
    seed : int
        Seed for the random phases.
    """

    def __init__(self, model: str = "none", amplitudes: Sequence[float] = (),
                 frequencies: Sequence[float] = (), phases: Sequence[float] | None = None,
                 seed: int = 0, n: int | None = None) -> None:
        self.model = D_TYPE.check(model)
        seed = D_SEED.check(seed)
        if model == "example3" and n is not None and n < 2:
            raise ValueError("disturbance.type: 'example3' needs order n >= 2")
        self.amplitudes = np.array(D_AMPLITUDES.check(amplitudes))
        m = self.amplitudes.size
        self.frequencies = np.array(D_FREQUENCIES.check(frequencies))
        if self.frequencies.size != m:
            raise ValueError(f"disturbance.frequencies: must have length {m} (one per "
                             f"amplitude), got {self.frequencies.size}")
        if phases is None:
            phases = np.random.default_rng(seed).uniform(0.0, 2 * np.pi, m)
        self.phases = np.array(D_PHASES.check(phases))
        if self.phases.size != m:
            raise ValueError(f"disturbance.phases: must have length {m} (one per amplitude), "
                             f"got {self.phases.size}")
        if model == "sinusoids" and self.amplitudes.size == 0:
            raise ValueError("disturbance.amplitudes: 'sinusoids' needs at least one term")
        self._terms = list(zip(self.amplitudes.tolist(), self.frequencies.tolist(),
                               self.phases.tolist()))

    def __call__(self, t: float, x) -> float:
        """d(x, t); ``x`` may be (n,) or (n, N)."""
        if self.model == "none":
            return 0.0
        if self.model == "example3":
            return 0.03 * x[0] + 0.01 * np.sin(x[1]) + 0.02 * np.sin(2.0 * t)
        return float(np.sum(self.amplitudes * np.sin(self.frequencies * t + self.phases)))

    def scalar(self, t: float, x: Sequence[float]) -> float:
        """d(x, t) for one state given as plain floats (the plant's fast path).

        The same formula as :meth:`__call__`, evaluated with :mod:`math`;
        the test suite checks that the two agree to round-off.
        """
        if self.model == "none":
            return 0.0
        if self.model == "example3":
            return 0.03 * x[0] + 0.01 * math.sin(x[1]) + 0.02 * math.sin(2.0 * t)
        return math.fsum(A * math.sin(w * t + p) for A, w, p in self._terms)


class MeasurementNoise:
    """Additive output noise eta at sample k, time t.

    Parameters
    ----------
    model : {"none", "sine", "gaussian"}
        ``sine``: amplitude sin(frequency t + phase) (Example 2: 0.001 sin 3t);
        ``gaussian``: N(0, std^2), drawn from a generator seeded by
        (seed, k), so a sample's noise does not depend on call order.
    """

    def __init__(self, model: str = "none", amplitude: float = 0.0, frequency: float = 0.0,
                 phase: float = 0.0, std: float = 0.0, seed: int = 0) -> None:
        self.model = N_TYPE.check(model)
        self.amplitude = N_AMPLITUDE.check(amplitude)
        self.frequency = N_FREQUENCY.check(frequency)
        self.phase = N_PHASE.check(phase)
        self.std = N_STD.check(std)
        self.seed = N_SEED.check(seed)

    def at(self, k: int, t: float) -> float:
        """Noise of sample k taken at time t."""
        if self.model == "none":
            return 0.0
        if self.model == "sine":
            return self.amplitude * float(np.sin(self.frequency * t + self.phase))
        return float(self.std * np.random.default_rng((self.seed, k)).standard_normal())

    def continuous(self, t: float) -> float:
        """Noise as a function of time (continuous reference; gaussian is not defined)."""
        if self.model == "gaussian":
            raise ValueError("noise.type: 'gaussian' has no continuous-time version")
        return self.at(0, t)


class CanonicalPlant:
    """The plant of eq. (1).

    Parameters
    ----------
    a : sequence of float
        System vector (x_n' = a.x + u + d), length n.
    c : sequence of float
        Output vector, length n.
    disturbance : Disturbance, optional
    noise : MeasurementNoise, optional
    substeps : int
        RK4 sub-steps per sample period.
    """

    def __init__(self, a: Sequence[float], c: Sequence[float] | None = None,
                 disturbance: Disturbance | None = None, noise: MeasurementNoise | None = None,
                 substeps: int = 4) -> None:
        self.a = np.array(SYSTEM_A.check(a))
        self.n = ORDER.check(self.a.size, where="system.a: length (order n)")
        if c is None or (hasattr(c, "__len__") and len(c) == 0):
            c = np.eye(self.n)[0]
        self.c = np.array(SYSTEM_C.check(c, self.n))
        if not np.any(self.c != 0):
            raise ValueError("system.c: the output vector must not be all zeros")
        self.disturbance = disturbance or Disturbance()
        self.noise = noise or MeasurementNoise()
        self.substeps = SUBSTEPS.check(substeps, where="plant.substeps")
        # plain-float copies for the one-state fast path of step()
        self._a_terms = [(i, ai) for i, ai in enumerate(self.a.tolist()) if ai != 0.0]
        self._d_scalar = None if self.disturbance.model == "none" else self.disturbance.scalar

    def rhs(self, t: float, x: np.ndarray, u) -> np.ndarray:
        """dx/dt of eq. (1); ``x`` (n,) or (n, N), ``u`` scalar or (N,)."""
        dx = np.empty_like(x)
        dx[:-1] = x[1:]
        dx[-1] = self.a @ x + u + self.disturbance(t, x)
        return dx

    def step(self, x: np.ndarray, u, t0: float, dt: float) -> np.ndarray:
        """Integrate over [t0, t0 + dt] with u held: ``substeps`` classic RK4 steps.

        ``x`` is one state (n,) with a scalar ``u``, or a batch (n, N) with
        ``u`` scalar or (N,).  One state takes a plain-float path
        (:meth:`_step_floats`, several times cheaper than numpy for a small state, which
        matters inside a 1 kHz loop: docs/BENCHMARKS.md); a batch takes the numpy path.  Both
        perform the same floating-point operations in the same order.
        """
        x = np.array(x, dtype=float)
        if x.ndim == 1 and isinstance(u, (float, int)):
            return np.array(self._step_floats(x.tolist(), float(u), float(t0), float(dt)))
        hstep = dt / self.substeps
        t = t0
        for i in range(self.substeps):
            k1 = self.rhs(t, x, u)
            k2 = self.rhs(t + 0.5 * hstep, x + (0.5 * hstep) * k1, u)
            k3 = self.rhs(t + 0.5 * hstep, x + (0.5 * hstep) * k2, u)
            k4 = self.rhs(t + hstep, x + hstep * k3, u)
            x = x + (hstep / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            t = t0 + (i + 1) * hstep
        return x

    def _last_rate(self, t: float, x: list[float], u: float) -> float:
        """x_n' = a.x + u + d(x, t) of eq. (1) for one state of plain floats."""
        s = 0.0
        for i, ai in self._a_terms:
            s += ai * x[i]
        s += u
        if self._d_scalar is not None:
            s += self._d_scalar(t, x)
        return s

    def _step_floats(self, x: list[float], u: float, t0: float, dt: float) -> list[float]:
        """:meth:`step` for one state as a list of floats (the chain x_i' = x_{i+1})."""
        h = dt / self.substeps
        hh = 0.5 * h
        c = h / 6.0
        f = self._last_rate
        t = t0
        for i in range(self.substeps):
            k1 = x[1:]
            k1.append(f(t, x, u))
            y = [xi + hh * ki for xi, ki in zip(x, k1)]
            k2 = y[1:]
            k2.append(f(t + hh, y, u))
            y = [xi + hh * ki for xi, ki in zip(x, k2)]
            k3 = y[1:]
            k3.append(f(t + hh, y, u))
            y = [xi + h * ki for xi, ki in zip(x, k3)]
            k4 = y[1:]
            k4.append(f(t + h, y, u))
            x = [xi + c * (q1 + 2.0 * q2 + 2.0 * q3 + q4)
                 for xi, q1, q2, q3, q4 in zip(x, k1, k2, k3, k4)]
            t = t0 + (i + 1) * h
        return x

    def output(self, x: np.ndarray, k: int, t: float) -> float:
        """Measured output y = c.x + eta of sample k at time t."""
        return float(self.c @ x) + self.noise.at(k, t)
