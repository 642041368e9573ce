"""Examples 1 and 3 of the paper (and the baselines of Example 1) from the shipped ROS
parameter files, sampled at 1 kHz as the ROS loop runs.  Example 2 (output feedback)
belongs with the observer's tests.

Measured values are printed (``pytest -s``) so the report can quote them.
"""

from __future__ import annotations

import copy
import math
import warnings

import numpy as np
import pytest

from pt_core.config import ClosedLoopConfig
from pt_core.metrics import compute_metrics
from pt_core.nodes import resolve_params
from pt_core.simulate import simulate_batch, simulate_continuous, simulate_sampled


def _load(example_path, name):
    return ClosedLoopConfig.from_file(example_path(name))


def _at_rate(cfg, rate):
    c = copy.deepcopy(cfg)
    for node in (c.plant, c.observer, c.controller):
        node["rate_hz"] = float(rate)
    return c


# --------------------------------------------------------------------------- Example 1

def test_example1_ntv(example_path):
    cfg = _load(example_path, "example1_ntv")
    tp = cfg.controller["tp"]
    tr = simulate_sampled(cfg)
    m = compute_metrics(tr, tp)
    nx = np.linalg.norm(tr.x, axis=1)
    post = tr.t >= tp
    # continuous reference, same law and guard, densely sampled on [0, tp - 1e-3]
    te = np.concatenate([np.linspace(0.0, tp - 0.01, 3000), np.linspace(tp - 0.01, tp - 1e-3, 50)])
    ref = simulate_continuous(cfg, te[-1], t_eval=np.unique(te))
    u_ref = np.max(np.abs(ref.u))
    int_ref = np.trapezoid(ref.u ** 2, ref.t)
    n_ref = np.linalg.norm(ref.x, axis=1)
    settle_ref = ref.t[np.nonzero(n_ref >= 1e-3)[0][-1] + 1]
    print(f"\nEx. 1 NTV (1 kHz): ||x(tp-)|| = {m['norm_x_at_tp']:.3g}, max|u| = "
          f"{m['max_abs_u']:.4f} (continuous {u_ref:.4f}), int u^2 = {m['int_u2']:.4f} "
          f"(continuous {int_ref:.4f}), settle 1e-3 at {m['settle_time_1e-3']} (continuous "
          f"{settle_ref:.3f}), max ||x|| after tp = {nx[post].max():.3g}, "
          f"max |u| after tp = {np.abs(tr.u[post]).max():.3g}")
    assert m["finite"] and m["norm_x_at_tp"] < 2e-13                  # measured 2.3e-14
    # sampled (1 kHz, zero-order hold) against continuous time
    assert m["max_abs_u"] == pytest.approx(u_ref, rel=5e-3)           # measured 1.1e-3
    assert m["int_u2"] == pytest.approx(int_ref, rel=5e-3)            # measured 1.7e-3
    assert m["settle_time_1e-3"] == pytest.approx(settle_ref, abs=0.01)   # measured 0.0013
    assert n_ref[-1] < 3e-14                                          # measured 3.9e-15
    # the post-tp (r = 0, Remark 3) law keeps the state at the origin
    assert np.all(nx[post] < 1.5e-14)                                 # measured 1.6e-15
    assert np.all(np.abs(tr.u[post]) < 4e-14)                         # measured 4.6e-15
    # convergence happens at tp, not long before
    assert nx[np.argmin(np.abs(tr.t - 0.5 * tp))] > 6e-3              # measured 0.056


@pytest.mark.parametrize("tp, bound", [
    (2.0, 5e-7),        # measured 5.6e-8 (seeds 1, 2: 4.3e-8, 8.0e-8)
    (4.0, 2e-10),       # measured 2.1e-11 (1.4e-11, 2.2e-11)
    (6.0, 3e-11),       # measured 3.7e-12 (2.4e-12, 3.5e-12)
])
def test_example1_batch_convergence_independent_of_x0(tp, bound, example_path, seed):
    """64 initial conditions in [-3, 3]^3: all at the origin at the last sample before tp,
    none long before.  (Much larger x0 converge late: Lemma 1, see docs/lemma1_tradeoff.md.)
    """
    cfg = _load(example_path, "example1_ntv")
    cfg.controller["tp"] = tp
    X0 = np.random.default_rng(seed).uniform(-3.0, 3.0, (3, 64))
    t, x, u = simulate_batch(cfg, X0, duration=tp + 0.5)
    nx = np.linalg.norm(x, axis=1)
    i_tp = int(np.nonzero(t < tp)[0][-1])
    i_half = int(np.argmin(np.abs(t - 0.5 * tp)))
    print(f"\nEx. 1 batch tp = {tp}: max ||x(tp-)|| = {nx[i_tp].max():.3g}, max |u| = "
          f"{np.abs(u).max():.3g}, max ||x|| after tp = {nx[t >= tp].max():.3g}")
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(u))
    assert np.all(nx[i_tp] < bound)
    assert np.all(nx[t >= tp] < bound)              # measured below the value at tp
    # measured at least 0.010 |x0| (seeds 1, 2: 0.0077, 0.0062)
    assert np.all(nx[i_half] > 1e-3 * np.linalg.norm(X0, axis=0))


def test_example1_guas(example_path):
    """r = 0, a = b = 0.01, k = 0.5: asymptotic (not at tp), near-exponential with rate k
    (eigenvalues of (J - J^T) - kI: -k, -k +- i sqrt 2), and close to u = -Kx.
    """
    cfg = _load(example_path, "example1_guas")
    tr = simulate_sampled(cfg)
    nx = np.linalg.norm(tr.x, axis=1)
    k = cfg.controller["ntv.k"]
    sel = (tr.t >= 10.0)
    slope = np.polyfit(tr.t[sel], np.log(nx[sel]), 1)[0]
    lin = copy.deepcopy(cfg)
    lin.controller = resolve_params("controller", {**{n: v for n, v in cfg.controller.items()
                                                      if not n.startswith("ntv.")},
                                                   "law": "linear", "linear.k": k})
    tl = simulate_sampled(lin)
    dev = np.max(np.abs(tl.x - tr.x)) / np.max(np.abs(tr.x))
    print(f"\nEx. 1 GUAS: ||x(6)|| = {nx[6000]:.3g}, ||x(30)|| = {nx[-1]:.3g}, log-slope "
          f"{slope:.4f} (k = {k}), max |u| = {np.abs(tr.u).max():.4f}, rel. deviation from "
          f"-Kx {dev:.2e}")
    assert nx[6000] > 1e-2                      # no convergence at tp = 6: measured 0.074
    assert nx[-1] < 1e-6 and np.all(np.isfinite(tr.u))     # measured 1.6e-7
    assert slope == pytest.approx(-k, rel=5e-3)            # measured 1.1e-3
    assert dev < 5e-5                                      # measured 9.6e-6


def test_song2017_baseline(example_path):
    """Shipped guard (freeze 1 s): finite, small at tp.  Without the guard the sampled loop
    diverges (as the file's comment says) while the continuous reference converges.
    """
    cfg = _load(example_path, "example1_song2017")
    tp = cfg.controller["tp"]
    tr = simulate_sampled(cfg)
    m = compute_metrics(tr, tp)
    print(f"\nSong 2017 (1 kHz, freeze 1 s): ||x(tp-)|| = {m['norm_x_at_tp']:.3g}, max|u| = "
          f"{m['max_abs_u']:.4f}, final ||x|| = {m['final_norm_x']:.3g} (u = 0 after tp)")
    assert m["finite"] and m["norm_x_at_tp"] < 3e-4       # measured 4.2e-5
    assert m["max_abs_u"] < 2.0                             # measured 1.05
    raw = copy.deepcopy(cfg)
    raw.controller["guard.freeze_before"] = 0.0
    te = np.linspace(0.0, tp - 1e-3, 1500)
    ref = simulate_continuous(raw, te[-1], t_eval=te)
    n_ref = np.linalg.norm(ref.x, axis=1)
    print(f"Song 2017 continuous, no guard: ||x(tp - 1e-3)|| = {n_ref[-1]:.3g}, max|u| = "
          f"{np.abs(ref.u).max():.4f}")
    assert n_ref[-1] < 2e-8 and np.abs(ref.u).max() < 2.0   # measured 2.5e-9, 1.05
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        bad = simulate_sampled(raw, duration=tp - 0.01)
        nb = np.linalg.norm(bad.x, axis=1)
    assert np.nanmax(nb) > 1e153 and not np.isfinite(nb[-1])   # measured 8.0e153, then overflow


# --------------------------------------------------------------------------- Example 3

X0_EX3 = [[1.0, -1.0], [2.0, -1.0], [3.0, -1.0], [-2.0, 0.0]]


def _dbar(x):
    return 0.03 * (np.abs(x[..., 0]) + 1.0)


def _F(t, x):
    return 0.03 * x[..., 0] + 0.01 * np.sin(x[..., 1]) + 0.02 * np.sin(2 * t)


@pytest.fixture(scope="module")
def ex3_runs(example_path):
    """One batch run per shipped tp file, the four initial conditions of Figs. 5 and 6."""
    out = {}
    for tp in (2, 3, 4):
        cfg = ClosedLoopConfig.from_file(example_path(f"example3_smc_tp{tp}"))
        assert cfg.controller["tp"] == float(tp)
        t, x, u = simulate_batch(cfg, np.array(X0_EX3).T, duration=tp + 1.5)
        out[tp] = (cfg, t, x, u)
    return out


@pytest.mark.parametrize("tp", [2, 3, 4])
def test_example3_smc(tp, ex3_runs):
    cfg, t, x, u = ex3_runs[tp]
    Ts = 1.0 / cfg.plant["rate_hz"]
    nx = np.linalg.norm(x, axis=1)                    # (samples, 4)
    i_tp = int(np.nonzero(t < tp)[0][-1])
    post = t >= tp
    xp = np.moveaxis(x[post], 1, 2)                   # (samples, 4, n)
    s_post = xp[..., 1] + 1.0 * xp[..., 0]            # Remark 6 surface, l1 = 1
    # one-sample chattering bound of the sign law: |s| <= (dbar + |F|) Ts
    chatter = np.max(_dbar(xp) + np.abs(_F(t[post][:, None], xp))) * Ts
    print(f"\nEx. 3 tp = {tp}: ||x(tp-)|| = {np.array2string(nx[i_tp], precision=2)}, "
          f"max ||x|| after tp = {nx[post].max():.3g}, max |s| after tp = "
          f"{np.abs(s_post).max():.3g} (bound {chatter:.3g}), max |u| before tp = "
          f"{np.array2string(np.abs(u[~post]).max(axis=0), precision=3)}, after = "
          f"{np.abs(u[post]).max():.3g}")
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(u))
    # at the origin at tp, for every x0: measured 6.5e-5, 2.6e-5, 3.2e-5 (tp = 2, 3, 4)
    assert np.all(nx[i_tp] < 1e-4)
    # not long before: measured at least 0.50, 0.26, 0.12
    assert np.all(nx[int(np.argmin(np.abs(t - 0.5 * tp)))] > 0.05)
    # kept there under the persistent disturbance: sampling-limited sliding band
    assert np.abs(s_post).max() <= 1.05 * chatter    # measured at most 0.9998 chatter
    assert nx[post].max() <= 2.2 * chatter           # measured at most 0.99 chatter
    # bounded control: before tp, and after tp |u| <= dbar + l1 |x2|
    assert np.abs(u[~post]).max() < 10.0             # measured 4.5, 1.8, 0.95
    # equality up to round-off: measured at most 5.2e-18 above
    assert np.all(np.abs(u[post]) <= _dbar(xp) + np.abs(xp[..., 1]) + 5e-17)
    # and the disturbance really is persistent: u does not vanish after tp
    assert np.abs(u[post]).max() > 0.02              # measured 0.030


def test_example3_control_magnitude_trends(ex3_runs):
    """Paper: |u| increases slightly with |x1(0)| (Fig. 5, tp = 2) and as tp decreases
    (Fig. 6, x0 = [-2, 0]).
    """
    _, t, _, u = ex3_runs[2]
    umax2 = np.abs(u[t < 2]).max(axis=0)
    assert umax2[0] < umax2[1] < umax2[2]
    ux = [np.abs(ex3_runs[tp][3][ex3_runs[tp][1] < tp, 3]).max() for tp in (2, 3, 4)]
    assert ux[0] > ux[1] > ux[2]


def test_example3_sliding_band_scales_with_sample_period(example_path):
    """The post-tp residual is the sampled sign law's chattering: halving Ts halves it."""
    cfg = _load(example_path, "example3_smc_tp2")
    res = []
    for rate in (1000.0, 2000.0):
        t, x, _ = simulate_batch(_at_rate(cfg, rate), np.array(X0_EX3).T, duration=3.0)
        res.append(np.linalg.norm(x[t >= 2.5], axis=1).max())
    assert 1.8 < res[0] / res[1] < 2.2, res          # measured 2.03


def test_example3_single_run_matches_file(example_path):
    """The file's own x0 through simulate_sampled, as pt-sim runs it."""
    cfg = _load(example_path, "example3_smc_tp2")
    tr = simulate_sampled(cfg, duration=3.0)
    m = compute_metrics(tr, 2.0)
    # measured 6.0e-6
    assert m["finite"] and m["norm_x_at_tp"] < 5e-5 and math.isfinite(m["max_abs_u"])
