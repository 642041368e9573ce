"""Timing helpers of the law benchmark (``bench_laws.py``): medians of rounds, gc off.

Every figure is the median of several rounds timed with :func:`time.perf_counter`;
the garbage collector is off inside a timed round (as :mod:`timeit` does).  Rounds of
several cases can be interleaved (:func:`time_round_robin`, :func:`paired_ratio`), so
that a burst of load on a shared machine spoils one round of many cases rather than
every round of one case.
"""

from __future__ import annotations

import gc
import math
import statistics
import time
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple

import numpy as np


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
