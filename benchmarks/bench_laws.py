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
round (as :mod:`timeit` does).  The parts: ``_law_cases.py`` (the point,
the orders, the targets, the objects timed), ``_timing.py`` (the timing
helpers), ``_sympy_reference.py`` (the sympy reference), ``_laws_report.py``
(environment, targets, the printed table); what this run measured on the
machine of record, and how long it takes, is in docs/BENCHMARKS.md.

Run from the repository root::

    tools/with_env.sh .venv python benchmarks/bench_laws.py [--quick] [--json]

With ``--json`` the table goes to stderr and stdout holds exactly one JSON
object (so ``... --json > bench.json`` works).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np

from _law_cases import (ALL_ORDERS, EXAMPLE1, FREEZE_BEFORE, GROWTH_ORDERS, H_A, H_B, REPO,
                        T_EVAL, TABLE_ORDERS, TP, bench_state, gain, make_ntv, make_observer,
                        make_smc)
from _laws_report import environment, evaluate_targets, format_report, load_average
from _sympy_reference import bench_sympy
from _timing import fit_exponent, once_round_robin, time_once, time_round_robin
from pt_core import jet
from pt_core.config import ClosedLoopConfig
from pt_core.simulate import simulate_batch, simulate_sampled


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
    for (n, case), st in time_round_robin(cases, rounds, round_s).items():
        res[n][case] = st
    for (n, case), st in once_round_robin(setups, setup_rounds).items():
        res[n][case] = st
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


def build_parser() -> argparse.ArgumentParser:
    """Command-line options."""
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--quick", action="store_true",
                   help="fewer/shorter rounds and a 1000-trajectory batch")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object on stdout (the table goes to stderr)")
    p.add_argument("--sympy-max", type=int, default=4, choices=(2, 3, 4, 5),
                   help="largest n of the sympy reference (its generation time grows steeply "
                        "with n; docs/BENCHMARKS.md)")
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
