"""Benchmark of the control-law core of ``pt_core``.

Measures, in one run on the current machine:

1. microseconds per call of :meth:`pt_core.ntv.NTVStateFeedback.compute`
   (r = 1, before tp) and :meth:`pt_core.smc.PTSlidingMode.compute` for
   n = 2..10, one :meth:`pt_core.observer.PrescribedTimeObserver.step` per n
   (when the observer module imports), and the one-time set-up (code
   generation + compile of :func:`pt_core.jet.chain_function`) per n;
2. a reference written "the obvious way": phi_n derived symbolically with
   sympy from the recursion of Theorem 1 and turned into a function with
   :func:`sympy.lambdify`, for n = 2..4 (5 with ``--sympy-max 5``), its
   generation time, its time per call, the ratio ours / sympy, and a check
   that both agree (relative difference < 1e-9) at the benchmark point;
3. the batch throughput of :func:`pt_core.simulate.simulate_batch` on
   Example 1 against a loop of single :func:`pt_core.simulate.simulate_sampled`
   runs;
4. the growth exponent of the time per call in n (log-log fit, n = 3..10).

Every figure is the median of several rounds timed with
:func:`time.perf_counter`; the garbage collector is off inside a timed
round (as :mod:`timeit` does).

Run from the repository root::

    tools/with_env.sh .venv python benchmarks/bench_laws.py [--quick] [--json]

With ``--json`` the table goes to stderr and stdout holds exactly one JSON
object (so ``... --json > bench.json`` works).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import gc
import json
import math
import os
import platform
import statistics
import sys
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

try:  # the documented invocation sets PYTHONPATH=src/pt_core; be forgiving otherwise
    import pt_core  # noqa: F401
except ImportError:  # pragma: no cover - convenience only
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                    "src", "pt_core"))

import numpy as np

from pt_core import jet
from pt_core.config import ClosedLoopConfig
from pt_core.ntv import NTVStateFeedback
from pt_core.simulate import simulate_batch, simulate_sampled
from pt_core.smc import PTSlidingMode

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE1 = os.path.join(REPO, "src", "pt_bringup", "config", "example1_ntv.yaml")

#: Orders of the headline table.
TABLE_ORDERS = (2, 3, 5, 8, 10)
#: Orders timed (the growth fit uses 3..10).
ALL_ORDERS = tuple(range(2, 11))
GROWTH_ORDERS = tuple(range(3, 11))

#: The benchmark point: before tp (phase "prescribed_time"), mu = 0.2.
T_EVAL = 1.0
TP = 6.0
H_A = 1.5  # a != b: the general h, not tanh
H_B = 1.0
FREEZE_BEFORE = 0.01

#: Targets (see docs/BENCHMARKS.md).
TARGET_N3_US = 5.0
TARGET_N3_US_FIRST = 10.0
TARGET_N10_US = 200.0
TARGET_N10_SETUP_S = 1.0
TARGET_EXPONENT = 3.0
AGREE_RTOL = 1e-9


# ---------------------------------------------------------------------------
# timing helpers
# ---------------------------------------------------------------------------

def _loop(fn: Callable, args: tuple, number: int) -> float:
    """Seconds taken by ``number`` calls of ``fn(*args)`` (gc off)."""
    gc_was = gc.isenabled()
    gc.disable()
    try:
        t0 = time.perf_counter()
        for _ in range(number):
            fn(*args)
        return time.perf_counter() - t0
    finally:
        if gc_was:
            gc.enable()


def time_per_call(fn: Callable, args: tuple, rounds: int, round_s: float) -> Dict[str, float]:
    """Median time per call of ``fn(*args)`` in microseconds.

    Parameters
    ----------
    fn : callable
        The function timed.
    args : tuple
        Its positional arguments (bound once, outside the loop).
    rounds : int
        Number of timed rounds; the median is reported.
    round_s : float
        Target duration of one round (s); the number of calls per round is
        calibrated to it.

    Returns
    -------
    dict
        ``us`` (median), ``us_min``, ``us_max`` over the rounds, ``calls``
        per round and ``rounds``.
    """
    number = 1
    while True:  # calibrate: double until one batch takes >= round_s / 5
        el = _loop(fn, args, number)
        if el >= round_s / 5.0 or number >= 1 << 24:
            break
        number *= 2
    number = max(1, int(math.ceil(number * round_s / max(el, 1e-9))))
    per = [_loop(fn, args, number) / number * 1e6 for _ in range(rounds)]
    return {"us": statistics.median(per), "us_min": min(per), "us_max": max(per),
            "calls": number, "rounds": rounds}


def time_once(fn: Callable, rounds: int, prepare: Optional[Callable] = None) -> Dict[str, float]:
    """Median wall time (s) of ``fn()`` over ``rounds`` runs, ``prepare()`` untimed before each."""
    per = []
    for _ in range(rounds):
        if prepare is not None:
            prepare()
        gc_was = gc.isenabled()
        gc.disable()
        try:
            t0 = time.perf_counter()
            fn()
            per.append(time.perf_counter() - t0)
        finally:
            if gc_was:
                gc.enable()
    return {"s": statistics.median(per), "s_min": min(per), "s_max": max(per), "rounds": rounds}


def time_round_robin(cases: Dict[Any, Tuple[Callable, tuple]], rounds: int,
                     round_s: float) -> Dict[Any, Dict[str, float]]:
    """Time per call (us) of many functions, their rounds interleaved.

    Each function's calls per round are calibrated first; then every round
    times each function once, in turn.  On a shared machine a burst of
    load then raises one round of many cases instead of all rounds of one
    case, and the median per case filters it out.

    Parameters
    ----------
    cases : dict
        key -> ``(fn, args)``.
    rounds, round_s :
        As in :func:`time_per_call`.

    Returns
    -------
    dict
        key -> the statistics of :func:`time_per_call`.
    """
    number = {key: time_per_call(fn, args, 1, round_s)["calls"]
              for key, (fn, args) in cases.items()}
    per: Dict[Any, List[float]] = {key: [] for key in cases}
    for _ in range(rounds):
        for key, (fn, args) in cases.items():
            per[key].append(_loop(fn, args, number[key]) / number[key] * 1e6)
    return {key: {"us": statistics.median(v), "us_min": min(v), "us_max": max(v),
                  "calls": number[key], "rounds": rounds} for key, v in per.items()}


def once_round_robin(cases: Dict[Any, Tuple[Callable, Optional[Callable]]],
                     rounds: int) -> Dict[Any, Dict[str, float]]:
    """:func:`time_once` for many ``(fn, prepare)`` cases, rounds interleaved."""
    per: Dict[Any, List[float]] = {key: [] for key in cases}
    for _ in range(rounds):
        for key, (fn, prepare) in cases.items():
            per[key].append(time_once(fn, 1, prepare)["s"])
    return {key: {"s": statistics.median(v), "s_min": min(v), "s_max": max(v),
                  "rounds": rounds} for key, v in per.items()}


def paired_ratio(fa: Callable, aa: tuple, fb: Callable, ab: tuple, rounds: int,
                 round_s: float) -> Dict[str, float]:
    """Time ``fa(*aa)`` against ``fb(*ab)`` in interleaved rounds.

    On a shared, noisy machine a ratio of two medians taken at different
    moments can be off by the load change in between; here each round times
    both functions back to back (alternating which goes first) and the
    reported ratio is the median of the per-round ratios.

    Parameters
    ----------
    fa, fb : callable
        The two functions.
    aa, ab : tuple
        Their arguments.
    rounds, round_s :
        As in :func:`time_per_call` (each function gets ``round_s`` per round).

    Returns
    -------
    dict
        ``a_us``, ``b_us`` (medians per call) and ``ratio`` (median of a/b).
    """
    na = time_per_call(fa, aa, 1, round_s / 2)["calls"]
    nb = time_per_call(fb, ab, 1, round_s / 2)["calls"]
    ta, tb, ratios = [], [], []
    for i in range(rounds):
        if i % 2 == 0:
            a = _loop(fa, aa, na) / na
            b = _loop(fb, ab, nb) / nb
        else:
            b = _loop(fb, ab, nb) / nb
            a = _loop(fa, aa, na) / na
        ta.append(a * 1e6)
        tb.append(b * 1e6)
        ratios.append(a / b)
    return {"a_us": statistics.median(ta), "b_us": statistics.median(tb),
            "ratio": statistics.median(ratios)}


def fit_exponent(ns: Sequence[int], ts: Sequence[float]) -> float:
    """Least-squares slope of log(t) against log(n)."""
    slope, _ = np.polyfit(np.log(np.asarray(ns, float)), np.log(np.asarray(ts, float)), 1)
    return float(slope)


# ---------------------------------------------------------------------------
# the objects timed
# ---------------------------------------------------------------------------

def bench_state(n: int) -> Tuple[float, ...]:
    """The benchmark state for order n: moderate, alternating signs."""
    return tuple(0.3 * (-1.0) ** i / (i + 1) for i in range(n))


def gain(n: int) -> float:
    """Gain k = 2n (> n as Theorems 1 and 3 require; k = 6 for n = 3 as in Example 1)."""
    return 2.0 * n


def make_ntv(n: int) -> NTVStateFeedback:
    """The NTV law of order n (r = 1, tp = 6 s, a = 0)."""
    return NTVStateFeedback(n, [0.0] * n, gain(n), H_A, H_B, r=1, tp=TP, k_post=1.0,
                            freeze_before=FREEZE_BEFORE)


def make_smc(n: int) -> PTSlidingMode:
    """The sliding-mode law of order n (tp = 6 s, dbar = 0.03 (1 + sum |x_i|))."""
    return PTSlidingMode(n, TP, gain(n), H_A, H_B, [0.03] * (n + 1),
                         freeze_before=FREEZE_BEFORE)


def make_observer(n: int):
    """A prescribed-time observer of order n, or None when the module is unavailable.

    Returns
    -------
    (object or None, str)
        The observer and ``""``, or None and the reason it was skipped.
    """
    try:
        from pt_core.observer import PrescribedTimeObserver
    except Exception as exc:  # noqa: BLE001 - any failure means "skip"
        return None, f"observer unavailable ({type(exc).__name__}: {exc})"
    try:
        r = [float(math.comb(n, i)) for i in range(1, n + 1)]  # (s + 1)^n
        obs = PrescribedTimeObserver(a=[0.0] * n, c=[1.0] + [0.0] * (n - 1), T=4.0, m0=3, r=r,
                                     xhat0=[0.0] * n, freeze_before=FREEZE_BEFORE)
    except Exception as exc:  # noqa: BLE001
        return None, f"observer construction failed ({type(exc).__name__}: {exc})"
    return obs, ""


# ---------------------------------------------------------------------------
# sympy reference ("the obvious way")
# ---------------------------------------------------------------------------

def sympy_phi(n: int):
    """phi_n of Theorem 1 derived symbolically, the obvious way.

    phi_1 = k/(tp - t) h(x1); z_1 = x1, z_i = x_i + phi_{i-1};
    phi_i = z_{i-1} + D(phi_{i-1}) + k/(tp - t) h(z_i), with D the total time
    derivative along x_j' = x_{j+1} and
    h(x) = (e^{ax} - e^{-bx}) / (a e^{ax} + b e^{-bx}).

    Returns
    -------
    (list, sympy.Expr)
        The argument symbols ``[x1..xn, t, k, a, b, tp]`` and phi_n.
    """
    import sympy as sp
    xs = sp.symbols(f"x1:{n + 1}")
    t, k, a, b, tp = sp.symbols("t k a b tp")

    def h(z):
        return (sp.exp(a * z) - sp.exp(-b * z)) / (a * sp.exp(a * z) + b * sp.exp(-b * z))

    def D(f):
        return sp.diff(f, t) + sum(sp.diff(f, xs[j]) * xs[j + 1] for j in range(n - 1))

    gain_t = k / (tp - t)
    z = xs[0]
    phi = gain_t * h(z)
    for i in range(2, n + 1):
        z_prev, z = z, xs[i - 1] + phi
        phi = z_prev + D(phi) + gain_t * h(z)
    return list(xs) + [t, k, a, b, tp], phi


def bench_sympy(n: int, ours: Tuple[Callable, tuple], chain: Tuple[Callable, tuple],
                ours_phi: float, rounds: int, round_s: float,
                with_default: bool) -> Dict[str, Any]:
    """Generate, time and check the sympy reference of order n.

    The reference is lambdified with ``modules="math"`` (the fastest variant
    for scalar calls) and, if ``with_default``, also with sympy's default
    modules (numpy/scipy); the ratios use the faster of the two.  ``ratio``
    compares the complete law (:meth:`NTVStateFeedback.compute`, phase logic
    and ``ControlOutput`` included) with the bare reference expression, the
    strict comparison the target is judged on; ``ratio_chain`` compares the
    compiled recursion alone (which also returns all z_i, phi_i and
    dphi_{n-1}).

    Parameters
    ----------
    n : int
        Order.
    ours, chain : (callable, tuple)
        Our law (``NTVStateFeedback.compute``) and compiled recursion, with
        their arguments at the benchmark point; each is timed in rounds
        interleaved with the reference (:func:`paired_ratio`).
    ours_phi : float
        Our phi_n at the benchmark point.
    rounds, round_s :
        As in :func:`time_per_call`.
    with_default : bool
        Also lambdify with the default modules.

    Returns
    -------
    dict
        Generation times, times per call, ratios and the relative difference.

    Raises
    ------
    AssertionError
        If ours and the reference differ by more than ``AGREE_RTOL`` (relative).
    """
    import sympy as sp
    t0 = time.perf_counter()
    syms, phi = sympy_phi(n)
    t_derive = time.perf_counter() - t0
    args = bench_state(n) + (T_EVAL, gain(n), H_A, H_B, TP)
    out: Dict[str, Any] = {"n": n, "derive_s": t_derive, "variants": {}}
    variants = [("math", ["math"])] + ([("default", None)] if with_default else [])
    for name, modules in variants:
        t0 = time.perf_counter()
        f = sp.lambdify(syms, phi, modules=modules) if modules else sp.lambdify(syms, phi)
        t_lamb = time.perf_counter() - t0
        val = float(f(*args))
        rel = abs(val - ours_phi) / max(abs(val), 1e-300)
        assert rel < AGREE_RTOL, (f"sympy reference ({name}) and pt_core disagree at n = {n}: "
                                  f"phi_n = {val!r} vs {ours_phi!r} (rel. diff {rel:.3g})")
        tm = time_per_call(f, args, rounds, round_s)
        out["variants"][name] = {"lambdify_s": t_lamb, "us": tm["us"], "us_min": tm["us_min"],
                                 "calls": tm["calls"], "phi_n": val, "rel_diff": rel, "_f": f}
    best = min(out["variants"], key=lambda v: out["variants"][v]["us"])
    for name, v in out["variants"].items():
        if name != best:
            v.pop("_f")
    out["reference"] = best
    out["generation_s"] = t_derive + out["variants"]["math"]["lambdify_s"]
    f_ref = out["variants"][best].pop("_f")
    pr = paired_ratio(ours[0], ours[1], f_ref, args, 3 * rounds, round_s)
    pc = paired_ratio(chain[0], chain[1], f_ref, args, 3 * rounds, round_s)
    out["ours_us"] = pr["a_us"]
    out["chain_us"] = pc["a_us"]
    out["sympy_us"] = pr["b_us"]
    out["ratio"] = pr["ratio"]
    out["ratio_chain"] = pc["ratio"]
    out["rel_diff"] = max(v["rel_diff"] for v in out["variants"].values())
    return out


# ---------------------------------------------------------------------------
# the benchmark
# ---------------------------------------------------------------------------

def bench_laws(orders: Sequence[int], rounds: int, round_s: float, setup_rounds: int,
               log: Callable[[str], None]) -> Tuple[Dict[int, Dict[str, Any]], str]:
    """Per-n time per call of the laws and the observer step, and the set-up time.

    Parameters
    ----------
    orders : sequence of int
        Orders n to time.
    rounds, round_s :
        As in :func:`time_per_call`.
    setup_rounds : int
        Rounds of the set-up timings (each after ``chain_function.cache_clear()``).
    log : callable
        Progress messages.

    Returns
    -------
    (dict, str)
        One row per n, and why the observer was skipped (``""`` if it was not).
    """
    res: Dict[int, Dict[str, Any]] = {}
    obs_note = ""
    cases: Dict[Tuple[int, str], Tuple[Callable, tuple]] = {}
    setups: Dict[Tuple[int, str], Tuple[Callable, Optional[Callable]]] = {}
    for n in orders:
        x = bench_state(n)
        ntv = make_ntv(n)
        smc = make_smc(n)
        out = ntv.compute(T_EVAL, x)
        assert out.phase == 0, "benchmark point must be before tp (phase prescribed_time)"
        res[n] = {"n": n, "n_ops": jet.chain_function(n, 1).n_ops,
                  "phi_n": ntv.law_parts(T_EVAL, x)[2][1][-1], "observer": None}
        cases[n, "ntv"] = (ntv.compute, (T_EVAL, x))
        cases[n, "chain"] = (jet.chain_function(n, 1).scalar,
                             (1.0 / (TP - T_EVAL), x, gain(n), H_A, H_B))
        cases[n, "smc"] = (smc.compute, (T_EVAL, x))
        obs, why = make_observer(n)
        if obs is not None:
            cases[n, "observer"] = (obs.step, (T_EVAL, 1e-3, 0.1, x[0], x[0]))
        else:
            obs_note = why

        # one-time set-up: code generation + compile of the (n, 1) chain, and the
        # cold construction of the NTV law (compiles the r = 1 and r = 0 chains)
        def gen_compile(n=n):
            compile(jet.chain_source(n, 1), f"<bench chain n={n}>", "exec")

        setups[n, "setup_codegen_compile"] = (gen_compile, None)
        setups[n, "setup_chain_function"] = (lambda n=n: jet.chain_function(n, 1),
                                             jet.chain_function.cache_clear)
        setups[n, "setup_ntv_cold"] = (lambda n=n: make_ntv(n), jet.chain_function.cache_clear)

    log(f"  {len(cases)} cases x {rounds} rounds of ~{round_s * 1e3:g} ms, round-robin ...")
    for (n, kind), st in time_round_robin(cases, rounds, round_s).items():
        res[n][kind] = st
    for (n, kind), st in once_round_robin(setups, setup_rounds).items():
        res[n][kind] = st
    for n in orders:
        row = res[n]
        log(f"  n = {n:2d}: ntv {row['ntv']['us']:8.2f} us, smc {row['smc']['us']:8.2f} us, "
            f"set-up {row['setup_ntv_cold']['s'] * 1e3:7.2f} ms")
    return res, obs_note


def bench_batch(n_traj: int, duration: float, single_runs: int, rounds: int) -> Dict[str, Any]:
    """Throughput of simulate_batch vs a loop of simulate_sampled on Example 1.

    Parameters
    ----------
    n_traj : int
        Initial conditions of the batch, uniform in [-2, 2]^n (fixed seed).
    duration : float
        Simulated seconds per run.
    single_runs : int
        Number of single :func:`simulate_sampled` runs per round.
    rounds : int
        Rounds (median reported).

    Returns
    -------
    dict
        Wall times and throughputs in trajectory-steps per second.
    """
    cfg = ClosedLoopConfig.from_file(EXAMPLE1)
    rate = float(cfg.plant["rate_hz"])
    steps = int(round(duration * rate))
    rng = np.random.default_rng(12345)
    x0s = rng.uniform(-2.0, 2.0, size=(int(cfg.plant["order"]), n_traj))
    # record only the first and last sample: the figure is the simulation, not the copying
    tb = time_once(lambda: simulate_batch(cfg, x0s, duration=duration, record_every=steps),
                   rounds)
    ts = time_once(lambda: [simulate_sampled(cfg, duration=duration) for _ in range(single_runs)],
                   rounds)
    batch_tp = n_traj * steps / tb["s"]
    single_tp = single_runs * steps / ts["s"]
    return {"config": os.path.relpath(EXAMPLE1, REPO), "n_traj": n_traj, "duration_s": duration,
            "rate_hz": rate, "steps": steps, "batch": tb, "single_runs": single_runs,
            "single": ts, "batch_traj_steps_per_s": batch_tp,
            "single_traj_steps_per_s": single_tp, "ratio_batch_over_single": batch_tp / single_tp}


def cpu_model() -> str:
    """The CPU model name from /proc/cpuinfo (or platform.processor())."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.lower().startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def load_average() -> Optional[List[float]]:
    """The 1/5/15-minute load averages (None where unavailable)."""
    try:
        return [round(v, 2) for v in os.getloadavg()]
    except (OSError, AttributeError):
        return None


def git_state() -> Dict[str, Any]:
    """Commit of the repository and whether ``src/pt_core`` differs from it."""
    import subprocess
    try:
        head = subprocess.run(["git", "-C", REPO, "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", REPO, "status", "--porcelain", "--", "src/pt_core"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "pt_core_modified": None}
    return {"commit": head or None, "pt_core_modified": bool(dirty)}


def environment() -> Dict[str, Any]:
    """Date, versions, CPU, load and commit of this run."""
    import scipy
    import sympy
    return {"date": _dt.datetime.now().astimezone().isoformat(timespec="seconds"),
            "python": platform.python_version(), "numpy": np.__version__,
            "scipy": scipy.__version__, "sympy": sympy.__version__, "cpu": cpu_model(),
            "cpu_count": os.cpu_count(), "platform": platform.platform(),
            "git": git_state()}


def evaluate_targets(laws: Dict[int, Dict[str, Any]], sym: List[Dict[str, Any]],
                     growth: Dict[str, float]) -> List[Dict[str, Any]]:
    """Pass/miss of each target of docs/BENCHMARKS.md.

    Parameters
    ----------
    laws : dict
        Output of :func:`bench_laws`.
    sym : list of dict
        Outputs of :func:`bench_sympy`.
    growth : dict
        Fitted exponents.

    Returns
    -------
    list of dict
        ``target``, ``value``, ``limit``, ``unit`` and ``met`` per target.
    """
    t: List[Dict[str, Any]] = []

    def add(name, value, limit, unit, ok):
        t.append({"target": name, "value": value, "limit": limit, "unit": unit, "met": bool(ok)})

    if 3 in laws:
        v = laws[3]["ntv"]["us"]
        add("NTV n=3 per call <= 5 us", v, TARGET_N3_US, "us", v <= TARGET_N3_US)
        add("NTV n=3 per call <= 10 us (first issue)", v, TARGET_N3_US_FIRST, "us",
            v <= TARGET_N3_US_FIRST)
    if 10 in laws:
        v = laws[10]["ntv"]["us"]
        add("NTV n=10 per call < 200 us", v, TARGET_N10_US, "us", v < TARGET_N10_US)
        s = laws[10]["setup_ntv_cold"]["s"]
        add("NTV n=10 set-up < 1 s", s, TARGET_N10_SETUP_S, "s", s < TARGET_N10_SETUP_S)
    for r in sym:
        add(f"NTV n={r['n']} law not slower than sympy ({r['reference']})", r["ratio"], 1.0,
            "ours/sympy", r["ratio"] <= 1.0)
    for key, what in (("ntv", "NTV compute"), ("chain", "compiled recursion")):
        if key in growth:
            add(f"growth of {what} time per call <= n^3", growth[key], TARGET_EXPONENT,
                "exponent", growth[key] <= TARGET_EXPONENT)
    return t


def format_report(result: Dict[str, Any]) -> str:
    """The human-readable table of a result dict built by :func:`main`."""
    env, laws = result["environment"], result["laws"]
    L: List[str] = []
    L.append(f"pt_core control-law benchmark  {env['date']}")
    L.append(f"Python {env['python']}, numpy {env['numpy']}, scipy {env['scipy']}, "
             f"sympy {env['sympy']}; {env['cpu']} x {env['cpu_count']}")
    git = env.get("git", {})
    dirty = " (src/pt_core modified)" if git.get("pt_core_modified") else ""
    L.append(f"commit {git.get('commit')}{dirty}; load average at start "
             f"{env.get('loadavg_start')}, at end {env.get('loadavg_end')}")
    L.append(f"mode: {'quick' if result['options']['quick'] else 'full'}; median of "
             f"{result['options']['rounds']} rounds; point t = {T_EVAL}, tp = {TP}, k = 2n, "
             f"a = {H_A}, b = {H_B}")
    L.append("")
    L.append("1. Time per call (us) and one-time set-up (ms)")
    L.append(f"{'n':>3} {'ops':>5} {'NTV':>9} {'(min)':>7} {'chain':>9} {'SMC':>9} "
             f"{'obs.step':>9} "
             f"{'gen+compile':>12} {'chain_fn':>9} {'NTV cold':>9}")
    for n in sorted(laws, key=int):
        r = laws[n]
        obs = f"{r['observer']['us']:9.2f}" if r["observer"] else f"{'n/a':>9}"
        L.append(f"{r['n']:3d} {r['n_ops']:5d} {r['ntv']['us']:9.2f} {r['ntv']['us_min']:7.2f} "
                 f"{r['chain']['us']:9.2f} "
                 f"{r['smc']['us']:9.2f} {obs} "
                 f"{r['setup_codegen_compile']['s'] * 1e3:12.3f} "
                 f"{r['setup_chain_function']['s'] * 1e3:9.3f} "
                 f"{r['setup_ntv_cold']['s'] * 1e3:9.3f}")
    L.append("  NTV/SMC = compute(t, x) incl. phase logic (median; (min) = fastest round);")
    L.append("  chain = compiled recursion alone; obs.step = one observer RK4 step;")
    L.append("  gen+compile = chain_source + compile (n, r=1); chain_fn = chain_function(n, 1)")
    L.append("  after cache_clear; NTV cold = NTVStateFeedback(...) after cache_clear")
    L.append("  (compiles the r = 1 and r = 0 chains).")
    if result.get("observer_note"):
        L.append(f"  observer skipped: {result['observer_note']}")
    L.append("")
    L.append("2. sympy reference (phi_n derived symbolically, lambdify)")
    L.append(f"{'n':>3} {'derive s':>9} {'lambdify s':>11} {'sympy us':>10} {'(default)':>10} "
             f"{'ours us':>9} {'ours/sympy':>11} {'chain/sympy':>12} {'rel diff':>9}")
    for r in result["sympy"]:
        d = r["variants"].get("default")
        dd = f"{d['us']:10.2f}" if d else f"{'-':>10}"
        L.append(f"{r['n']:3d} {r['derive_s']:9.3f} {r['variants']['math']['lambdify_s']:11.3f} "
                 f"{r['sympy_us']:10.2f} {dd} {r['ours_us']:9.2f} "
                 f"{r['ratio']:11.4f} {r['ratio_chain']:12.4f} {r['rel_diff']:9.1e}")
    L.append("  sympy us = lambdify(modules='math'); (default) = lambdify default modules")
    L.append("  (timed alone);")
    L.append("  ours = NTV compute (the whole law), chain = compiled recursion alone, each timed")
    L.append("  in rounds interleaved with the faster sympy variant (ratio = median of per-round")
    L.append("  ratios); rel diff = |phi_n(ours) - phi_n(sympy)| / |phi_n| at the point.")
    b = result["batch"]
    L.append("")
    L.append(f"3. Batch throughput, {b['config']}, {b['duration_s']:g} s at {b['rate_hz']:g} Hz")
    L.append(f"  simulate_batch, {b['n_traj']} trajectories: {b['batch']['s']:.3f} s -> "
             f"{b['batch_traj_steps_per_s']:.3e} trajectory-steps/s")
    L.append(f"  {b['single_runs']} x simulate_sampled:            {b['single']['s']:.3f} s -> "
             f"{b['single_traj_steps_per_s']:.3e} trajectory-steps/s")
    L.append(f"  ratio batch/single: {b['ratio_batch_over_single']:.1f}")
    g = result["growth"]
    L.append("")
    L.append(f"4. Growth, log-log fit over n = {GROWTH_ORDERS[0]}..{GROWTH_ORDERS[-1]}: "
             f"NTV n^{g['ntv']:.2f}, chain n^{g['chain']:.2f}, SMC n^{g['smc']:.2f}, "
             f"ops n^{g['n_ops']:.2f}, set-up n^{g['setup_chain_function']:.2f}")
    L.append("")
    L.append("Targets")
    for t in result["targets"]:
        L.append(f"  [{'met ' if t['met'] else 'MISS'}] {t['target']}: {t['value']:.4g} "
                 f"{t['unit']} (limit {t['limit']:g})")
    return "\n".join(L)


def build_parser() -> argparse.ArgumentParser:
    """Command-line options."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true",
                   help="fewer/shorter rounds and a 1000-trajectory batch (under ~30 s)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object on stdout (the table goes to stderr)")
    p.add_argument("--sympy-max", type=int, default=4, choices=(2, 3, 4, 5),
                   help="largest n of the sympy reference (5 takes ~30 s or more to generate)")
    p.add_argument("--batch-size", type=int, default=None,
                   help="trajectories of the batch run (default 10000, 1000 with --quick)")
    return p


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Run the benchmark; return the exit status (0, or 1 if the sympy check fails).

    Parameters
    ----------
    argv : sequence of str, optional
        Command-line arguments (default ``sys.argv[1:]``).
    """
    args = build_parser().parse_args(argv)
    quick = args.quick
    rounds = 5 if quick else 9
    round_s = 0.005 if quick else 0.03
    setup_rounds = 3 if quick else 7
    n_traj = args.batch_size or (1000 if quick else 10000)
    single_runs = 2 if quick else 5
    batch_rounds = 3

    out_stream = sys.stderr if args.json else sys.stdout

    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    t_start = time.perf_counter()
    load_start = load_average()
    log("timing the laws ...")
    laws, obs_note = bench_laws(ALL_ORDERS, rounds, round_s, setup_rounds, log)

    log("sympy reference ...")
    sym: List[Dict[str, Any]] = []
    try:
        for n in range(2, args.sympy_max + 1):
            x = bench_state(n)
            ours = (make_ntv(n).compute, (T_EVAL, x))
            chain = (jet.chain_function(n, 1).scalar, (1.0 / (TP - T_EVAL), x, gain(n), H_A, H_B))
            r = bench_sympy(n, ours, chain, laws[n]["phi_n"], rounds,
                            round_s if n < 5 else max(round_s, 0.1), with_default=n <= 4)
            sym.append(r)
            log(f"  n = {n}: generation {r['generation_s']:.2f} s, sympy {r['sympy_us']:.2f} us,"
                f" ours/sympy {r['ratio']:.4f}")
    except AssertionError as exc:
        print(f"bench_laws: {exc}", file=sys.stderr)
        return 1

    log("batch throughput ...")
    batch = bench_batch(n_traj, 1.0, single_runs, batch_rounds)

    growth = {
        "ntv": fit_exponent(GROWTH_ORDERS, [laws[n]["ntv"]["us"] for n in GROWTH_ORDERS]),
        "chain": fit_exponent(GROWTH_ORDERS, [laws[n]["chain"]["us"] for n in GROWTH_ORDERS]),
        "smc": fit_exponent(GROWTH_ORDERS, [laws[n]["smc"]["us"] for n in GROWTH_ORDERS]),
        "n_ops": fit_exponent(GROWTH_ORDERS, [laws[n]["n_ops"] for n in GROWTH_ORDERS]),
        "setup_chain_function": fit_exponent(
            GROWTH_ORDERS, [laws[n]["setup_chain_function"]["s"] for n in GROWTH_ORDERS]),
        "orders": list(GROWTH_ORDERS),
    }
    env = environment()
    env["loadavg_start"], env["loadavg_end"] = load_start, load_average()
    result: Dict[str, Any] = {
        "environment": env,
        "options": {"quick": quick, "rounds": rounds, "round_s": round_s,
                    "setup_rounds": setup_rounds, "sympy_max": args.sympy_max,
                    "point": {"t": T_EVAL, "tp": TP, "k": "2n", "h_a": H_A, "h_b": H_B,
                              "x": "0.3 (-1)^i / (i + 1), i = 0..n-1",
                              "freeze_before": FREEZE_BEFORE}},
        "laws": {str(n): laws[n] for n in laws},
        "table_orders": list(TABLE_ORDERS),
        "observer_note": obs_note,
        "sympy": sym,
        "batch": batch,
        "growth": growth,
    }
    result["targets"] = evaluate_targets(laws, sym, growth)
    result["total_s"] = time.perf_counter() - t_start
    print(format_report(result), file=out_stream)
    print(f"(total {result['total_s']:.1f} s)", file=out_stream)
    if args.json:
        print(json.dumps(result, indent=1, sort_keys=False))
    return 0


if __name__ == "__main__":
    sys.exit(main())
