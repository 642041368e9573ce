"""The law benchmark's run environment, targets and printed table (``bench_laws.py``)."""

from __future__ import annotations

import datetime as _dt
import os
import platform
from typing import Any, Dict, List, Optional

import numpy as np

from _law_cases import GROWTH_ORDERS, H_A, H_B, REPO, T_EVAL, TP
from targets import TARGETS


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
    """Pass/miss of each law target (:data:`targets.TARGETS`).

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

    def add(key, name, value, unit):
        rule = TARGETS[key]
        t.append({"target": f"{name} {rule.text}", "value": value, "limit": rule.limit,
                  "unit": unit, "met": rule.met(value)})

    if 3 in laws:
        v = laws[3]["ntv"]["us"]
        add("ntv_n3_us", "NTV n=3 per call", v, "us")
        add("ntv_n3_us_first", "NTV n=3 per call (first issue)", v, "us")
    if 10 in laws:
        add("ntv_n10_us", "NTV n=10 per call", laws[10]["ntv"]["us"], "us")
        add("ntv_n10_setup_s", "NTV n=10 set-up", laws[10]["setup_ntv_cold"]["s"], "s")
    for r in sym:
        add("sympy_ratio", f"NTV n={r['n']} law against sympy ({r['reference']}):", r["ratio"],
            "ours/sympy")
    for key, what in (("ntv", "NTV compute"), ("chain", "compiled recursion")):
        if key in growth:
            add("growth_exponent", f"growth of {what} time per call: exponent", growth[key],
                "exponent")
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
