"""Run every benchmark and print one table, or one JSON object with ``--json``.

    python benchmarks/run.py            # full (make bench)
    python benchmarks/run.py --quick --json

Benchmarks are not tests: they measure on a shared, noisy machine and report
ratios measured in the same run (see docs/BENCHMARKS.md, which also says how
long each command takes).  The table has one row per headline figure: its
value, the reference measured in the same run, their ratio, and its target
(``targets.py``, the one table of them) where there is one.  A figure measured in rounds or
episodes (the real-time ones) is their median, shown with its min and max (``spread``, and
``reference_spread`` for the reference).  The JSON object holds every figure of the scripts
(``laws``, ``loop``, ``realtime``: bench_realtime.py; ``robot``: bench_robot.py, the MuJoCo
arm) and the same rows (``summary``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from targets import TARGETS

HERE = Path(__file__).resolve().parent


def _run(script: str, quick: bool) -> dict:
    """The JSON object printed by ``script --json`` (a path in ``benchmarks/``, or absolute).

    Raises
    ------
    SystemExit
        If the script exits non-zero (e.g. ``bench_laws.py`` when its sympy reference and
        pt_core disagree): no table is printed from a failed benchmark.
    """
    cmd = [sys.executable, str(HERE / script), "--json"] + (["--quick"] if quick else [])
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        raise SystemExit(f"run.py: {script} exited with status {out.returncode}:\n"
                         f"{out.stderr[-2000:]}")
    text = out.stdout
    return json.loads(text[text.index("{"):])


def _row(figure: str, value: float, unit: str, reference: str = "", ref_value=None,
         target: str = "", met=None, ratio=None, spread=None, ref_spread=None) -> dict:
    """One row of the table; ``ratio`` defaults to ``value / ref_value``; ``spread`` and
    ``ref_spread``: (min, max) of a median's rounds.
    """
    if ratio is None and ref_value:
        ratio = value / ref_value
    return {"figure": figure, "value": value, "unit": unit, "reference": reference,
            "reference_value": ref_value, "ratio": ratio, "target": target, "met": met,
            "spread": spread, "reference_spread": ref_spread}


def _judged(key: str, value: float) -> dict:
    """``target`` (the rule text of target ``key``) and ``met`` (whether ``value`` meets it),
    the keyword arguments of :func:`_row`.
    """
    return {"target": TARGETS[key].text, "met": TARGETS[key].met(value)}


def summary_rows(result: dict) -> list[dict]:
    """The headline figures of a run of both scripts, with references and targets."""
    rows = []
    laws, loop = result["laws"], result["loop"]
    sympy = {s["n"]: s for s in laws["sympy"]}
    for n in (2, 3, 5, 8, 10):
        law = laws["laws"].get(str(n))
        if law is None:
            continue
        ref = sympy.get(n)
        # the figure shown: timed interleaved with the sympy reference where there is one
        us = ref["ours_us"] if ref else law["ntv"]["us"]
        target, met = "", None
        if n in (3, 10):
            t = TARGETS["ntv_n3_us" if n == 3 else "ntv_n10_us"]
            target, met = t.text, t.met(us)
        if ref:
            # judged, and shown, on the median of the per-round ratios (paired_ratio)
            t = TARGETS["sympy_ratio"]
            target += (", " if target else "") + t.text
            met = (met is not False) and t.met(ref["ratio"])
            rows.append(_row(f"NTV law n={n} (interleaved)", us, "us",
                             "sympy phi_n, lambdified", ref["sympy_us"], target, met,
                             ratio=ref["ratio"]))
        else:
            rows.append(_row(f"NTV law n={n}", us, "us", target=target, met=met))
        rows.append(_row(f"SMC law n={n}", law["smc"]["us"], "us"))
        rows.append(_row(f"observer step n={n}", law["observer"]["us"], "us"))
    if "10" in laws["laws"]:
        s = laws["laws"]["10"]["setup_ntv_cold"]["s"]
        rows.append(_row("NTV set-up n=10", s, "s", **_judged("ntv_n10_setup_s", s)))
    g = laws["growth"]["ntv"]
    rows.append(_row("growth of the NTV law in n", g, "exponent",
                     **_judged("growth_exponent", g)))
    b = laws["batch"]
    rows.append(_row(f"batch, {b['n_traj']} trajectories", b["batch_traj_steps_per_s"],
                     "traj-steps/s", "single runs", b["single_traj_steps_per_s"]))
    for ex in ("events", "single_threaded"):
        pp = loop[f"pingpong_{ex}"]["round_trips_per_s"]
        for case, what in (("ex1", "Example 1"), ("ex2", "Example 2")):
            r = loop[f"lockstep_{case}_{ex}"]["steps_per_s"]
            judged = (_judged("lockstep_vs_pingpong", r / pp) if (case, ex) == ("ex1", "events")
                      else {})
            rows.append(_row(f"lockstep {what}, {ex}", r, "steps/s", f"ping-pong, {ex}", pp,
                             **judged))
    if "lockstep_ex1_events_best_effort" in loop:
        pp = loop["pingpong_events_best_effort"]["round_trips_per_s"]
        r = loop["lockstep_ex1_events_best_effort"]["steps_per_s"]
        rows.append(_row("lockstep Example 1, events, best effort", r, "steps/s",
                         "ping-pong, best effort", pp))
    rows += timer_rows(loop)
    for key in sorted(k for k in loop if k.startswith("recorder_")):
        rec = loop[key]
        rows.append(_row(f"{key} lost", rec["lost"], "messages",
                         **_judged("recorder_lost", rec["lost"])))
    rows += realtime_rows(result) + robot_rows(result)
    bare = loop["bare_rclpy_node_rss_mb"]
    for node in ("plant", "controller", "observer"):
        rss = loop["lockstep_ex2_events"][f"rss_mb_{node}"]
        rows.append(_row(f"RSS {node} after start-up", rss, "MB", "bare rclpy node", bare,
                         **_judged("rss_ratio", rss / bare)))
    soak = loop.get("soak_120s")
    if soak:
        for node in ("plant", "controller", "recorder"):
            gr = soak[node]["growth_mb"]
            rows.append(_row(f"soak 120 s: {node} RSS growth", gr, "MB",
                             **_judged("soak_growth", soak[node]["slope_mb_per_10min"])))
        rows.append(_row("soak 120 s: state samples lost by the recorder",
                         soak["state_samples_lost"], "samples",
                         **_judged("soak_lost", soak["state_samples_lost"])))
    return rows


def _spread(d: dict, key: str, scale: float = 1.0):
    lo_hi = d.get("spread", {}).get(key)
    return None if lo_hi is None else (scale * lo_hi[0], scale * lo_hi[1])


def _timer_ratio(r: dict, bare: dict, key: str):
    """The median of the paired per-round ratios when the rounds gave them, else the ratio
    of the medians; a bare timer that missed nothing: 1 if the plant did not either.
    """
    paired = r.get("ratio_to_bare", {}).get(key, {})
    if paired.get("n"):
        return paired["median"]
    if key not in bare:
        return None
    if bare[key]:
        return r[key] / bare[key]
    return 1.0 if r[key] == 0 else float("inf")


def timer_rows(loop: dict) -> list[dict]:
    """The plant's timer (jitter p99, missed periods) and loop latency in real time."""
    rows = []
    for key in ("realtime_500hz", "realtime_1000hz", "realtime_1000hz_fifo50"):
        if key not in loop or "jitter_p99_ms" not in loop[key]:
            continue
        r, bare = loop[key], loop.get(key.replace("realtime", "bare_timer"), {})
        # judged: the default scheduling against the bare timer of the same time (a ratio),
        # SCHED_FIFO on its own (what a robot's loop must hold)
        judged = {"realtime_1000hz": ("realtime_jitter_ratio", "realtime_missed_ratio"),
                  "realtime_1000hz_fifo50": ("jitter_p99_ms", "missed_percent")}.get(key)
        for i, (what, k, unit, scale) in enumerate((
                ("jitter p99", "jitter_p99_ms", "ms", 1.0),
                ("missed periods", "missed_fraction", "%", 100.0))):
            ratio = _timer_ratio(r, bare, k)
            v = scale * r[k]
            rule = {}
            if judged and judged[i].startswith("realtime_") and ratio is not None:
                rule = _judged(judged[i], ratio)
            elif judged and not judged[i].startswith("realtime_"):
                rule = _judged(judged[i], v)
            rows.append(_row(f"{key} {what}", v, unit, "bare rclpy timer, same time",
                             scale * bare[k] if k in bare else None, **rule, ratio=ratio,
                             spread=_spread(r, k, scale), ref_spread=_spread(bare, k, scale)))
        for q in ("p50", "p99"):
            k = f"latency.{q}_ms"
            if k in r:
                rule = _judged("realtime_latency_ms", r[k]) if judged and q == "p99" else {}
                rows.append(_row(f"{key} latency {q}", r[k], "ms", **rule,
                                 spread=_spread(r, k)))
    return rows


#: Accuracy rows: (figure, the defaults' case, its uncompensated reference, target key).  On
#: Example 2 the defaults are no compensation (``latency.compensation: auto`` on an
#: estimate): the case is its own reference.
ACCURACY = (
    ("realtime Example 1 norm_x_at_tp", "ex1_auto_input", "ex1_none_input",
     "realtime_ex1_norm"),
    ("realtime Example 2 norm_x_at_tp", "ex2_none_composed", "ex2_none_composed",
     "realtime_ex2_norm"),
    ("realtime Example 1 norm_x_at_tp, sched_priority 50", "ex1_auto_fifo50",
     "ex1_none_fifo50", "realtime_ex1_norm"),
    ("realtime Example 2 norm_x_at_tp, sched_priority 50", "ex2_none_composed_fifo50",
     "ex2_none_composed_fifo50", "realtime_ex2_norm_fifo"),
)


def _median(case: dict, key: str):
    fig = case.get("summary", {}).get(key)
    return (None, None) if fig is None else (fig["median"], (fig["min"], fig["max"]))


def realtime_rows(result: dict) -> list[dict]:
    """bench_realtime.py's rows (each the median over a case's episodes, the uncompensated
    case as the reference, judged on its target and on the reference) and the one-process
    lockstep loop against the two-process ping-pong (only with a ``bench_realtime.py`` run
    in ``result``).
    """
    rt, loop = result.get("realtime"), result["loop"]
    if not rt:
        return []
    rows = []
    for figure, on_name, off_name, key in ACCURACY:
        on, off = rt.get(on_name, {}), rt.get(off_name, {})
        v, spread = _median(on, "norm_x_at_tp")
        if v is None:
            continue
        ref, ref_spread = _median(off, "norm_x_at_tp")
        target = TARGETS[key]
        rows.append(_row(figure, v, "", "latency.compensation: none", ref,
                         f"{target.text}, <= reference",
                         target.met(v) and (ref is None or v <= ref), spread=spread,
                         ref_spread=ref_spread))
        what, _, suffix = figure.partition(" norm_x_at_tp")
        for key, name in (("matched", "matched samples"), ("samples", "samples published")):
            m, m_spread = _median(on, key)
            if m is not None:
                rows.append(_row(f"{what} {name}{suffix}", m, "samples",
                                 "without compensation", _median(off, key)[0],
                                 spread=m_spread))
    lat, lat_spread = _median(rt.get("ex2_none_composed", {}), "latency.p99_ms")
    if lat is not None:
        rows.append(_row("realtime Example 2 composed latency p99", lat, "ms",
                         **_judged("realtime_latency_ms", lat), spread=lat_spread))
    comp = loop.get("lockstep_ex1_events_composed")
    if comp:
        pp = comp.get("pingpong_events", loop["pingpong_events"])["round_trips_per_s"]
        v = comp["steps_per_s"]
        paired = comp.get("ratio_to_pingpong_same_executor")
        ratio = paired["median"] if isinstance(paired, dict) and paired.get("n") else v / pp
        rows.append(_row("composed lockstep Example 1", v, "steps/s", "ping-pong, events", pp,
                         **_judged("composed_vs_pingpong", ratio), ratio=ratio,
                         spread=_spread(comp, "steps_per_s"),
                         ref_spread=_spread(comp.get("pingpong_events", {}),
                                            "round_trips_per_s")))
    return rows


def robot_rows(result: dict) -> list[dict]:
    """The robot's rows: the lockstep MuJoCo arm against the canonical plant (one run of
    ``bench_robot.py``), and its |e(tp)| per joint in real time at 200 Hz.
    """
    robot = result.get("robot")
    if not robot:
        return []
    arm, ex1 = robot["lockstep_arm_events"], robot["lockstep_ex1_events"]
    rows = [_row("lockstep MuJoCo arm (2 joints, computed torque), events",
                 arm["steps_per_s"], "steps/s", "lockstep Example 1, events (same run)",
                 ex1["steps_per_s"])]
    rt = robot.get("realtime_arm_200hz", {})
    for joint in ("joint1", "joint2"):
        v = rt.get(f"abs_e_at_tp_{joint}")
        if v is not None:
            rows.append(_row(f"realtime MuJoCo arm 200 Hz |e(tp)| {joint}", v, "rad",
                             **_judged("robot_realtime_abs_e", v)))
    return rows


def _fmt(v) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return "met" if v else "MISSED"
    if isinstance(v, int):
        return str(v)
    return f"{v:.4g}"


def _fmt_spread(lo_hi) -> str:
    return "" if not lo_hi else f"{_fmt(lo_hi[0])}..{_fmt(lo_hi[1])}"


def print_table(rows: list[dict]) -> None:
    """One fixed-width table of the summary rows (a median with its min..max)."""
    head = ["figure", "value", "min..max", "unit", "reference", "ref. value", "ref. min..max",
            "ratio", "target", "status"]
    body = [[r["figure"], _fmt(r["value"]), _fmt_spread(r.get("spread")), r["unit"],
             r["reference"], _fmt(r["reference_value"]), _fmt_spread(r.get("reference_spread")),
             _fmt(r["ratio"]), r["target"], _fmt(r["met"])] for r in rows]
    widths = [max(len(x) for x in col) for col in zip(head, *body)]
    for line in [head, ["-" * w for w in widths], *body]:
        print("  ".join(x.ljust(w) for x, w in zip(line, widths)).rstrip())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args(argv)
    result = {"laws": _run("bench_laws.py", a.quick), "loop": _run("bench_loop.py", a.quick),
              "realtime": _run("bench_realtime.py", a.quick),
              "robot": _run("bench_robot.py", a.quick)}
    result["summary"] = summary_rows(result)
    if a.json:
        print(json.dumps(result, indent=2))
    else:
        print_table(result["summary"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
