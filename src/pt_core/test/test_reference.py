"""Setpoints and trajectories (pt_core.reference) against independent references:
sympy's derivation of the n = 2 laws on the error, solve_ivp's regulation loop from the
shifted initial state, the analytic sine.
"""

from __future__ import annotations

import math
import random
import re

import numpy as np
import pytest
import sympy as sp

from pt_core.config import ClosedLoopConfig, build_controller
from pt_core.nodes import resolve_params
from pt_core.paramfile import load_params_file
from pt_core.reference import Tracking, first_sample_at, untracked_cause
from pt_core.registry import LAWS, law_names
from pt_core.simulate import simulate_continuous, simulate_sampled

A2 = [0.7, -0.3]          # a non-zero system vector: the law's -a.x must be the state's
COMMON2 = {"order": 2, "system.a": A2, "system.c": [1.0, 0.0], "rate_hz": 1000.0}


def _cfg2(x0, duration=3.0, **ctrl) -> ClosedLoopConfig:
    c = {"law": "ntv", "tp": 1.0, "ntv.k": 3.0, "guard.freeze_before": 0.01, **ctrl}
    return ClosedLoopConfig.from_sections({
        "plant": {**COMMON2, "x0": x0, "duration": duration}, "observer": COMMON2,
        "controller": {**COMMON2, **c}})


# ------------------------------------------------------------------- the law on e, by hand

def _sympy_laws():
    """u of the NTV law (eqs. 7-9) and of the SMC law (eqs. 34-36) on e for n = 2, in tau.

    Written out from the recursion: z1 = e1, Phi1 = k mu h(z1), z2 = e2 + Phi1,
    phi_2 = dPhi1/dtau + z1 + k mu h(z2) with e1' = e2 and mu' = mu^2, so
    u_ntv = -a.x + r'' - phi_2; s = z2 and u_smc = -dbar(x) sign(s) - dPhi1/dtau
    - k mu h(s) + r''.
    """
    tau, tp, k, ha, hb = sp.symbols("tau t_p k h_a h_b", positive=True)
    e1f = sp.Function("e1")(tau)
    x1, x2, e1, e2, a1, a2, rdd, c0, c1, c2 = sp.symbols("x1 x2 e1 e2 a1 a2 rdd c0 c1 c2")

    def h(z):
        return (sp.exp(ha * z) - sp.exp(-hb * z)) / (ha * sp.exp(ha * z) + hb * sp.exp(-hb * z))

    mu = 1 / (tp - tau)
    Phi1 = k * mu * h(e1f)
    dPhi1 = sp.diff(Phi1, tau).subs(sp.Derivative(e1f, tau), e2).subs(e1f, e1)
    Phi1 = Phi1.subs(e1f, e1)
    z2 = e2 + Phi1
    phi2 = dPhi1 + e1 + k * mu * h(z2)
    u_ntv = -(a1 * x1 + a2 * x2) + rdd - phi2
    dbar = c0 + c1 * sp.Abs(x1) + c2 * sp.Abs(x2)
    u_smc = -dbar * sp.sign(z2) - dPhi1 - k * mu * h(z2) + rdd
    syms = (tau, tp, k, ha, hb, x1, x2, e1, e2, a1, a2, rdd, c0, c1, c2)
    return sp.lambdify(syms, u_ntv, "mpmath"), sp.lambdify(syms, u_smc, "mpmath")


U_NTV, U_SMC = _sympy_laws()


def test_ntv_on_the_error_equals_the_hand_derived_law_for_n2(seed):
    """Setpoint schedule and sine, a != 0: u = -a.x + r'' - phi_2(x - r, tau)."""
    rng = np.random.default_rng(seed)
    k, ha, hb, tp = 3.5, 1.3, 0.6, 2.0
    base = {**COMMON2, "law": "ntv", "tp": tp, "ntv.k": k, "ntv.h_a": ha, "ntv.h_b": hb,
            "guard.freeze_before": 0.0}
    sched = build_controller(resolve_params("controller", {
        **base, "reference.times": [0.0, 2.5], "reference.values": [1.0, -0.5]}))
    A, f, off, ph = 0.8, 0.3, 0.2, 0.4
    sine = build_controller(resolve_params("controller", {
        **base, "reference.sine.amplitude": A, "reference.sine.frequency": f,
        "reference.sine.offset": off, "reference.sine.phase": ph}))
    assert isinstance(sched, Tracking) and isinstance(sine, Tracking)
    w = 2 * math.pi * f
    ts = sp.Symbol("t")
    r_sym = off + A * sp.sin(w * ts + ph)
    for t, start, value in ((0.3, 0.0, 1.0), (1.9, 0.0, 1.0), (2.5, 2.5, -0.5),
                            (3.7, 2.5, -0.5)):
        x = rng.uniform(-1.5, 1.5, 2)
        want = U_NTV(t - start, tp, k, ha, hb, x[0], x[1], x[0] - value, x[1], *A2, 0.0,
                     0, 0, 0)
        got = sched.compute(t, tuple(x))
        assert got.u == pytest.approx(float(want), rel=1e-12, abs=1e-12)  # measured ~1e-16
        assert got.phase == 0 and got.mu == pytest.approx(1.0 / (tp - (t - start)), rel=1e-14)
    for t in (0.4, 1.1, 1.95):
        x = rng.uniform(-1.5, 1.5, 2)
        r = [float(sp.diff(r_sym, ts, i).subs(ts, t)) for i in range(3)]
        want = U_NTV(t, tp, k, ha, hb, x[0], x[1], x[0] - r[0], x[1] - r[1], *A2, r[2], 0, 0, 0)
        assert sine.compute(t, tuple(x)).u == pytest.approx(float(want), rel=1e-12, abs=1e-12)


def test_smc_on_the_error_equals_the_hand_derived_law_for_n2(seed):
    """s = e2 + k mu h(e1) on the error; the bound dbar(x) on the state."""
    rng = np.random.default_rng(seed)
    k, ha, hb, tp, dbar = 3.0, 1.0, 1.0, 2.0, [0.03, 0.02, 0.01]
    law = build_controller(resolve_params("controller", {
        **COMMON2, "law": "smc", "tp": tp, "smc.k": k, "smc.h_a": ha, "smc.h_b": hb,
        "smc.dbar": dbar, "guard.freeze_before": 0.0,
        "reference.times": [0.0, 3.0], "reference.values": [0.5, 2.0]}))
    for t, start, value in ((0.5, 0.0, 0.5), (1.5, 0.0, 0.5), (3.2, 3.0, 2.0)):
        x = rng.uniform(-1.5, 1.5, 2)
        want = U_SMC(t - start, tp, k, ha, hb, x[0], x[1], x[0] - value, x[1], *A2, 0.0, *dbar)
        assert law.compute(t, tuple(x)).u == pytest.approx(float(want), rel=1e-12, abs=1e-12)


# -------------------------------------------------------------- segments, sampled and continuous

def test_segments_begin_at_the_first_sample_at_or_after_their_time():
    assert first_sample_at(0.0, 1000.0) == 0.0
    assert first_sample_at(8.0, 1000.0) == 8.0
    assert first_sample_at(0.0105, 1000.0) == 0.011
    assert first_sample_at(0.3, 3.0) == 1.0 / 3.0   # no sample at 0.3: the next one, 1/3
    cfg = _cfg2([0.0, 0.0], duration=1.0, **{"reference.times": [0.0, 0.0105],
                                             "reference.values": [1.0, 2.0]})
    tr = simulate_sampled(cfg, 0.02)
    assert set(tr.segment_start[tr.t < 0.011]) == {0.0}
    assert set(tr.segment_start[tr.t >= 0.011]) == {0.011}
    assert np.all(tr.ref[tr.t >= 0.011, 0] == 2.0)


def test_schedule_through_solve_ivp_reaches_each_setpoint_as_regulation_does():
    """Each segment of the continuous closed loop (solve_ivp) is the regulation loop from the
    shifted initial state e(start) = x(start) - (value, 0): the same ||e|| just before the
    reach time (start + tp - 1 ms; the continuous loop's last stiff millisecond is left out
    as in test_examples.py).
    """
    times, values, tp = [0.0, 1.5], [1.0, -0.5], 1.0
    cfg = _cfg2([-1.0, 0.5], **{"reference.times": times, "reference.values": values})
    probe = np.array([0.0, tp - 1e-3, 1.5, 1.5 + tp - 1e-3])
    tr = simulate_continuous(cfg, probe[-1], t_eval=probe)
    assert np.allclose(tr.segment_start, [0.0, 0.0, 1.5, 1.5])
    e = tr.x - tr.ref
    for j, (s0, v) in enumerate(zip(times, values)):
        e0 = tr.x[tr.t == s0][0] - [v, 0.0]
        reg = simulate_continuous(_cfg2(list(e0)), tp - 1e-3, t_eval=np.array([0.0, tp - 1e-3]))
        got = np.linalg.norm(e[tr.t == s0 + tp - 1e-3][0])
        want = np.linalg.norm(reg.x[-1])
        print(f"\nsegment {j}: ||e(start + tp - 1 ms)|| = {got:.9g}, regulation {want:.9g}, "
              f"relative difference {abs(got - want) / want:.2g}")
        # measured: relative difference 3.0e-10 and 1.5e-10 (two solver runs, rtol 1e-10)
        assert got == pytest.approx(want, rel=3e-9)
        assert got < 1e-3                                   # measured 8.2e-5, 7.7e-5


def test_example4_every_setpoint_reached_in_the_sampled_loop(example_path):
    """The sampled loop (1 kHz, ZOH) of example4_setpoints.yaml: |e| at the last sample
    before each reach time, and each segment from e(start) is the regulation run from there.
    """
    cfg = ClosedLoopConfig.from_file(str(example_path("example4_setpoints")))
    tr = simulate_sampled(cfg)
    norm_e = np.linalg.norm(tr.x - tr.ref, axis=1)
    for s0, v in zip([0.0, 8.0, 16.0], [1.0, -0.5, 0.25]):
        i = np.nonzero(tr.t < s0 + 6.0)[0][-1]
        assert tr.segment_start[i] == s0 and tr.ref[i, 0] == v
        assert norm_e[i] < 3e-11                        # measured 2.9e-12, 2.9e-13, 8.4e-13
    from pt_core.metrics import compute_metrics
    segs = compute_metrics(tr, 6.0)["segments"]
    assert [s["start"] for s in segs] == [0.0, 8.0, 16.0]
    assert all(s["norm_e_at_reach"] < 1e-6 and not s["cut_short"] for s in segs)
    assert segs[0]["max_abs_u"] == pytest.approx(2.4993, abs=1e-4)   # measured 2.49930


def test_runtime_setpoint_change_begins_a_segment_at_that_sample(example_path):
    """``changes={k: {reference.setpoint}}``: the segment from t_k is the sampled regulation
    loop from e(t_k) (a = 0, so the plant is shift invariant in x1); an unrelated change
    (ntv.k) later does not begin a segment.
    """
    sec = load_params_file(str(example_path("example1_ntv")))
    cfg = ClosedLoopConfig.from_sections(sec)
    k0, k1 = 7000, 9000
    tr = simulate_sampled(cfg, 14.0, changes={k0: {"controller": {"reference.setpoint": 1.5}},
                                              k1: {"controller": {"ntv.k_post": 1.0}}})
    assert tr.segment_start[k0 - 1] == 0.0 and set(tr.segment_start[k0:]) == {7.0}
    e0 = tr.x[k0] - [1.5, 0.0, 0.0]
    sec["plant"] = {**sec["plant"], "x0": [float(v) for v in e0]}
    reg = simulate_sampled(ClosedLoopConfig.from_sections(sec), 7.0)
    e = tr.x[k0:] - tr.ref[k0:]
    # the same up to the rounding of x1 = r + e1 (2e-16), which the gains near tp amplify:
    # measured max 5.4e-11 (at 5.991 s into the segment), u 5.2e-8 (|u| up to 2.5)
    assert np.max(np.abs(e - reg.x)) < 5e-10
    assert np.max(np.abs(tr.u[k0:] - reg.u)) < 5e-7
    i = k0 + 5999
    assert tr.t[i] == pytest.approx(12.999)
    assert np.linalg.norm(e[5999]) < 1e-11              # measured 1.1e-12


def test_sine_tracking_example5(example_path):
    """example5_tracking.yaml: e = x - (r, r') with the analytic sine, reached at tp."""
    cfg = ClosedLoopConfig.from_file(str(example_path("example5_tracking")))
    tr = simulate_sampled(cfg)
    w = 2 * math.pi * 0.1
    e = np.column_stack([tr.x[:, 0] - np.sin(w * tr.t), tr.x[:, 1] - w * np.cos(w * tr.t)])
    i = np.nonzero(tr.t < 4.0)[0][-1]
    assert np.linalg.norm(e[i]) < 1e-7                            # measured 9.4e-9
    # after tp the r = 0 law (k_post = 1) keeps the zero-order-hold error small
    assert np.max(np.linalg.norm(e[tr.t >= 4.0], axis=1)) < 1e-3   # measured 9.3e-5


def test_output_feedback_tracks_on_the_estimate(example_path):
    """Theorem 2 on xhat - r: example 2 with a setpoint 0.5 reaches it at tp."""
    sec = load_params_file(str(example_path("example2_output_feedback")))
    sec["controller"] = {**sec["controller"], "reference.setpoint": 0.5}
    cfg = ClosedLoopConfig.from_sections(sec)
    tr = simulate_sampled(cfg)
    tp = cfg.controller["tp"]
    i = np.nonzero(tr.t < tp)[0][-1]
    e = tr.x[i] - tr.ref[i]
    assert tr.ref[i, 0] == 0.5
    # measured 2.9e-7 (the regulation case of example 2: 2.6e-7 at the same sample)
    assert np.linalg.norm(e) < 1e-6


# ------------------------------------------------------------------------------ bad input

@pytest.mark.parametrize("ctrl,words", [
    ({"reference.times": [0.0, 1.0], "reference.values": [1.0]},
     ["reference.values", "same length"]),
    ({"reference.times": [0.0, 2.0, 2.0], "reference.values": [1.0, 2.0, 3.0]},
     ["reference.times", "strictly increasing"]),
    ({"reference.times": [3.0, 1.0], "reference.values": [1.0, 2.0]},
     ["reference.times", "strictly increasing"]),
    ({"reference.times": [-1.0], "reference.values": [1.0]}, ["reference.times", ">= 0"]),
    ({"reference.times": [0.0], "reference.values": [float("nan")]},
     ["reference.values", "finite"]),
    ({"reference.setpoint": float("inf")}, ["reference.setpoint", "finite"]),
    ({"reference.sine.amplitude": 1.0, "reference.times": [0.0],
      "reference.values": [1.0]}, ["reference.sine.amplitude", "excludes"]),
    ({"reference.sine.frequency": -1.0}, ["reference.sine.frequency", "[0, 10000]"]),
    ({"law": "linear", "reference.setpoint": 1.0}, ["reference", "does not track"]),
])
def test_bad_reference_parameters_rejected_with_the_rule(ctrl, words):
    with pytest.raises(ValueError) as exc:
        build_controller(resolve_params("controller", {**COMMON2, **ctrl}, strict=False))
    for w in words:
        assert w in str(exc.value), str(exc.value)


@pytest.mark.parametrize("name", law_names())
def test_a_reference_is_taken_only_by_a_law_that_tracks(name, law_params, seed):
    """The registry's ``tracks`` decides, for parameters and topic samples alike: a law that
    tracks is wrapped in Tracking; any other refuses ``reference.setpoint`` naming the rule.
    """
    p = law_params(name, max(2, LAWS[name].min_order), random.Random(seed),
                   **{"reference.setpoint": 1.0})
    tracking = [nm for nm, spec in LAWS.items() if spec.tracks]
    if LAWS[name].tracks:
        assert untracked_cause(name) is None
        assert isinstance(build_controller(p), Tracking)
    else:
        assert untracked_cause(name) == f"law_{name}_cannot_track"
        with pytest.raises(ValueError, match=re.escape(
                f"reference: law {name!r} does not track a reference (one of {tracking})")):
            build_controller(p)


def test_default_reference_is_the_bare_law():
    law = build_controller(resolve_params("controller", COMMON2))
    assert not isinstance(law, Tracking)


def test_stream_segments_latest_sample_and_a_new_stream_after_a_pause():
    """The sample with the latest t <= the input time; a stream begins a segment at the first
    sample it is due; a gap > stream_gap is a new stream and a new segment.
    """
    law = build_controller(resolve_params("controller", {**COMMON2, "tp": 1.0,
                                                         "reference.setpoint": 0.5}))
    ref = law.reference
    assert ref.segment(0.2).source == "setpoint" and ref.segment(0.2).start == 0.0
    for t in (1.0, 1.1, 1.2):
        ref.add_stream_sample(t, [t, 1.0, 0.0])
    assert ref.segment(0.999).source == "setpoint"     # not due yet: the setpoint holds
    seg = ref.segment(1.15)
    assert seg.source == "stream" and seg.start == 1.15
    assert ref.values(seg, 1.15) == (1.1, 1.0, 0.0)
    ref.add_stream_sample(1.3, [7.0])                # t,r: zero derivatives
    assert ref.values(ref.segment(1.35), 1.35) == (7.0, 0.0, 0.0)
    assert ref.segment(1.35).start == 1.15           # same stream, same segment
    ref.add_stream_sample(2.0, [3.0])                # 0.7 s after 1.3 > stream_gap 0.5
    assert ref.segment(1.9).start == 1.15 and ref.values(ref.segment(1.9), 1.9)[0] == 7.0
    assert ref.segment(2.0).start == 2.0
    with pytest.raises(ValueError, match="not after"):
        ref.add_stream_sample(2.0, [1.0])
    with pytest.raises(ValueError, match="r_d2"):
        ref.add_stream_sample(2.1, [1.0, 2.0])


def test_pt_sim_verdict_per_segment_and_exit_status(example_path, tmp_path, capsys):
    """pt-sim prints a verdict per segment and exits 1 when one misses its --tol."""
    import json

    from pt_core.cli import main
    f = str(example_path("example4_setpoints"))
    assert main(["--params-file", f, "--out", str(tmp_path / "a"), "--no-plots"]) == 0
    out = capsys.readouterr().out
    assert out.count("reached (< 1e-06)") == 3, out
    metrics = json.loads((tmp_path / "a" / "metrics.json").read_text())
    segs = metrics["segments"]
    assert [s["reach_time"] for s in segs] == [6.0, 14.0, 22.0]
    # a setpoint run reports the error first, never ||x|| (x1 reaches r, not 0)
    assert list(metrics)[0] == "norm_e_at_tp" and "norm_x_at_tp" not in metrics
    assert out.lstrip().startswith("metric") and out.index("norm_e_at_tp") < out.index("int_u2")
    # ||x - r|| at the last sample before each reach time, from the CSV and the file's
    # setpoints (1, -0.5, 0.25; derivatives 0)
    run = np.genfromtxt(tmp_path / "a" / "trajectory.csv", delimiter=",", names=True)
    t, x = run["t"], np.column_stack([run["x1"], run["x2"], run["x3"]])
    for value, start, r in zip(metrics["norm_e_at_tp"], (0.0, 8.0, 16.0), (1.0, -0.5, 0.25)):
        i = np.nonzero(t < start + 6.0)[0][-1]
        assert value == np.linalg.norm(x[i] - [r, 0.0, 0.0]) and value < 3e-11
    e = np.linalg.norm(x - [0.25, 0.0, 0.0], axis=1)     # the last segment's error
    assert metrics["final_norm_e"] == e[-1]
    assert metrics["settle_time_1e-3"] == t[np.nonzero(e >= 1e-3)[0][-1] + 1]   # 20.853
    # ||e|| at the reach times is 2.9e-12, 2.9e-13, 8.4e-13: a bound of 1e-12 misses one
    assert main(["--params-file", f, "--out", str(tmp_path / "b"), "--no-plots",
                 "--tol", "1e-12"]) == 1
    captured = capsys.readouterr()
    assert captured.out.count("MISSED") == 1 and "missed the setpoint" in captured.err
