#!/usr/bin/env python3
"""Regenerate the golden bags of ``tests/data/`` (``make golden``).

Run it when a change in behaviour is intended (a law, the observer, the plant's
integration, the wire format), then review and commit the new ``tests/data/``::

    tools/with_env.sh .venv python tools/make_golden_bags.py            # all four
    tools/with_env.sh .venv python tools/make_golden_bags.py --example 2
    tools/with_env.sh .venv python tools/make_golden_bags.py --example arm   # the MuJoCo arm
    tools/with_env.sh .venv python tools/make_golden_bags.py decimate SRC DST --every 10 \\
        [--topics state control]                                        # the decimation step

For each example of ``tests/golden.py`` (``GOLDEN``, and ``ROBOT_GOLDEN``: the MuJoCo arm,
whose nodes are simulator, bridge and a controller per joint, checked against
``pt_mujoco_sim.episode.run_lockstep`` instead of ``simulate_sampled``) it

1. writes the golden parameter file ``tests/data/<name>.yaml``: the example's file of
   ``src/pt_bringup/config`` (verbatim, Examples 1 and 3) or a derived one (Example 2 at
   200 Hz for 6 s, ``guard.freeze_before`` 0.05 s for observer and controller), with a
   header comment;
2. runs the example in lockstep with the real node processes of the colcon install tree
   (``controller_node``, ``observer_node`` for Example 2, ``plant_node``) started with
   exactly that file, on a private ROS domain, recorded by the project's recorder
   ``ros2_ws/install/pt_bag/lib/pt_bag/record_node`` into a temporary bag (rosbag2
   version 9, mcap, ``ros_distro: jazzy``, the publishers' QoS);
3. checks the full recording: every sample present, and state, output, estimate and control
   equal to pt_core's ``simulate_sampled`` of the same file to 1e-12 relative (a golden bag
   must be right, not just reproducible);
4. **decimates** it (:func:`decimate`): a new bag written with ``bag_writer.BagWriter`` with
   the same connections (type, definition, RIHS01 hash, offered QoS) and the recorder's
   receive timestamps, holding every ``every``-th sample time of the recorded topics
   (lockstep retransmissions of a sample are dropped), and ``custom_data`` saying where it
   came from; it replaces ``tests/data/<name>/``.

The decimation is valid for replay only where the consumer is memoryless (the controller:
Examples 1 and 3); Example 2 feeds the stateful observer and keeps every sample.
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path
from typing import Sequence

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO / "tests")]

from golden import (DATA, GOLDEN, ROBOT_GOLDEN, Golden, assert_samples_equal,  # noqa: E402
                    samples_of_bag)

CONFIG = REPO / "src" / "pt_bringup" / "config"


# ------------------------------------------------------------------------ decimation


def decimate(src: Path | str, dst: Path | str, every: int,
             topics: Sequence[str] | None = None,
             custom_data: dict[str, str] | None = None) -> dict[str, int]:
    """Write bag ``dst`` with every ``every``-th sample of bag ``src``.

    The sample times (``data[0]``) of all selected ``Float64MultiArray`` topics are sorted;
    times number 0, every, 2 every, ... are kept, and each kept sample is written once per
    topic (a lockstep retransmission, same time and values, is dropped). Connections keep
    the recorded type, definition, RIHS01 hash and offered QoS; messages keep their receive
    timestamps and CDR bytes. ``custom_data`` of ``src`` is kept and extended. Returns the
    messages written per topic.
    """
    from pt_bag.bag_io import (FLOAT64_MULTI_ARRAY, iter_raw, jazzy_typestore, read_metadata,
                               resolve_topic)
    from pt_bag.bag_writer import BagWriter
    from rosbags.highlevel import AnyReader

    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    src, dst = Path(src), Path(dst)
    if dst.exists():
        raise ValueError(f"{dst} exists already, not overwriting")
    store = jazzy_typestore()
    with AnyReader([src], default_typestore=store) as reader:
        names = list(reader.topics)
        wanted = names if topics is None else [resolve_topic(names, t) for t in topics]
        if None in wanted:
            raise ValueError(f"topics {list(topics or [])} not all in {src} (has {names})")
        conns = {}
        for c in reader.connections:
            if c.topic in wanted and c.topic not in conns:
                if c.msgtype != FLOAT64_MULTI_ARRAY:
                    raise ValueError(f"{c.topic}: only {FLOAT64_MULTI_ARRAY} topics carry a "
                                     f"sample time, not {c.msgtype}")
                conns[c.topic] = c
    qos = {t: [] for t in conns}
    with AnyReader([src], default_typestore=store) as reader:
        for c in reader.connections:
            if c.topic in qos:
                qos[c.topic] += list(getattr(c.ext, "offered_qos_profiles", []) or [])

    def sample_time(raw: bytes) -> float:
        return float(store.deserialize_cdr(raw, FLOAT64_MULTI_ARRAY).data[0])

    times = sorted({sample_time(raw) for _, _, raw in iter_raw(src, list(conns))})
    keep = set(times[::every])
    custom = dict(read_metadata(src).get("custom_data") or {})
    custom.update(custom_data or {})
    written: set[tuple[str, float]] = set()
    with BagWriter(dst, custom_data={k: str(v) for k, v in custom.items()}) as bag:
        for topic in sorted(conns, key=wanted.index):
            c = conns[topic]
            bag.add_topic(topic, c.msgtype, qos[topic], msgdef=c.msgdef.data, rihs01=c.digest)
        for conn, ts, raw in iter_raw(src, list(conns)):
            t = sample_time(raw)
            if t in keep and (conn.topic, t) not in written:
                written.add((conn.topic, t))
                bag.write(conn.topic, ts, raw)
        counts = bag.counts
    return counts


# ------------------------------------------------------------------------- recording


def write_params(g: Golden, out: Path) -> Path:
    """Write the golden parameter file of ``g`` (base file, or derived) with a header."""
    from pt_ros_common.testing import derived_params
    base = CONFIG / f"{g.base}.yaml"
    head = (f"# Golden parameter file of tests/data/{g.name}/ (tools/make_golden_bags.py):\n"
            f"# the nodes of that recording ran with exactly this file.\n"
            f"# {g.about}.\n")
    if g.changes:
        changes = {}
        for section, values in g.changes:
            changes.setdefault(section, {}).update(values)
        derived_params(base, out, **changes)
        body = out.read_text()
        desc = "; ".join(f"{s}: " + ", ".join(f"{k} = {v}" for k, v in vals.items())
                         for s, vals in changes.items())
        head += f"# Derived from src/pt_bringup/config/{g.base}.yaml: {desc}.\n"
    else:
        body = base.read_text()
        head += f"# Verbatim copy of src/pt_bringup/config/{g.base}.yaml.\n"
    out.write_text(head + body)
    return out


def record(g: Golden, params: Path, raw: Path, work: Path, timeout: float = 600.0) -> str:
    """Run ``g``'s example in lockstep with the real nodes and record ``raw``."""
    from pt_ros_common.testing import executable
    from ros_harness import RosTestEnv, start_process
    work.mkdir(parents=True, exist_ok=True)
    env = RosTestEnv(work)
    try:
        status = env.collect("/mujoco_sim/status" if g.robot else "/plant/status")
        rec = start_process(env, [executable("pt_bag", "record_node"), "--out", raw,
                                  "--topics", *g.topics], "record_node")
        if g.robot:
            from ros_harness import start_robot
            start_robot(env, params, ("-p", "autostart:=false"))
        else:
            env.start("pt_controller", "controller_node", params)
            if g.uses_observer:
                env.start("pt_observer", "observer_node", params)
            env.start("pt_plant_sim", "plant_node", params, ("-p", "autostart:=false"))

        def recorder_ready() -> bool:
            return all(any(i.node_name == "record_node"
                           for i in env.node.get_subscriptions_info_by_topic("/" + t))
                       and env.node.count_publishers("/" + t) > 0 for t in g.topics)

        env.spin_until(recorder_ready, 60.0, "the recorder to subscribe to every topic")
        env.wait_matched([status.sub])
        end = time.monotonic() + 1.0   # let the recorder's readers match every writer
        while time.monotonic() < end:
            env.executor.spin_once(timeout_sec=0.05)
        env.call_trigger("/mujoco_sim/reset" if g.robot else "/plant/reset")
        t0 = time.monotonic()
        env.spin_until(lambda: bool(status) and status[-1].data[2] == 1.0, timeout,
                       f"the {g.base} episode to finish")
        wall = time.monotonic() - t0
        end = time.monotonic() + 1.0   # the last messages reach the recorder
        while time.monotonic() < end:
            env.executor.spin_once(timeout_sec=0.05)
        rc = env.stop(rec)
        summary = env.log(rec).strip().splitlines()[-1] if env.log(rec).strip() else ""
        if rc != 0:
            raise RuntimeError(f"record_node exited with {rc}:\n{env.log(rec)[-3000:]}")
        return f"{int(status[-1].data[1])} samples in {wall:.1f} s wall; {summary}"
    finally:
        env.close()


def expected_samples(g: Golden, params: Path):
    """``(t, {topic: values})`` of the run a golden bag must hold: pt_core's simulate_sampled
    of ``params``, or for a robot pt_mujoco_sim's offline lockstep loop.
    """
    import numpy as np
    if g.robot:
        from pt_core.robot import load_robot_file
        from pt_mujoco_sim.episode import run_lockstep
        ep = run_lockstep(load_robot_file(str(params)))
        out = {}
        for i, name in enumerate(ep.chains):
            j = ep.names.index(name)
            out[f"{name}/state"] = np.column_stack([ep.q[:, j], ep.qd[:, j]])
            out[f"{name}/control"] = ep.u[:, i:i + 1]
        return ep.t, out
    from pt_core.config import ClosedLoopConfig
    from pt_core.simulate import simulate_sampled
    ref = simulate_sampled(ClosedLoopConfig.from_file(str(params)))
    return ref.t, {"state": ref.x, "output": ref.y[:, None], "control": ref.u[:, None],
                   "state_estimate": ref.xhat}


def check_recording(g: Golden, params: Path, raw: Path) -> None:
    """Every sample recorded, and equal to pt_core's simulate_sampled of ``params`` (a robot:
    the offline lockstep loop, :func:`expected_samples`).
    """
    import numpy as np

    ref_t, expected = expected_samples(g, params)
    for topic in g.topics:
        t, v, labels = samples_of_bag(raw, topic)
        if not np.array_equal(t, ref_t):
            lost = np.setdiff1d(ref_t, t)
            raise RuntimeError(f"{topic}: {lost.size} samples not recorded "
                               f"(first t = {lost[:5].tolist()})")
        assert_samples_equal(ref_t, expected[topic], t, v, what=f"recorded {topic} vs pt_core",
                             labels=labels)


def make(g: Golden, keep_raw: Path | None = None, attempts: int = 3) -> None:
    """Regenerate one golden bag and its parameter file."""
    DATA.mkdir(parents=True, exist_ok=True)
    params = write_params(g, g.params)
    with tempfile.TemporaryDirectory(prefix="golden-") as tmp:
        work = Path(tmp)
        raw = work / "raw"
        for attempt in range(1, attempts + 1):
            print(f"{g.name}: recording {params.relative_to(REPO)} ...", flush=True)
            print(f"{g.name}: {record(g, params, raw, work / f'run{attempt}')}", flush=True)
            try:
                check_recording(g, params, raw)
                break
            except RuntimeError as exc:  # samples lost by the recorder: record again
                if attempt == attempts:
                    raise
                print(f"{g.name}: attempt {attempt}: {exc}", flush=True)
                if keep_raw is not None:
                    keep_raw.mkdir(parents=True, exist_ok=True)
                    shutil.copytree(raw, keep_raw / f"{g.name}.failed{attempt}")
                shutil.rmtree(raw)
        reference = "the offline lockstep loop" if g.robot else "pt_core's simulate_sampled"
        print(f"{g.name}: recording complete and equal to {reference}", flush=True)
        new = work / "golden" / g.name  # the mcap file is named after the bag directory
        new.parent.mkdir()
        counts = decimate(raw, new, g.every, g.topics, custom_data={
            "golden": g.about,
            "golden_params": g.params.name,
            "golden_decimation": (f"every {g.every}th sample" if g.every > 1 else
                                  "every sample") + f" of {', '.join(g.topics)}",
            "golden_tool": "tools/make_golden_bags.py",
        })
        shutil.rmtree(g.bag, ignore_errors=True)
        shutil.copytree(new, g.bag)
        if keep_raw is not None:
            keep_raw.mkdir(parents=True, exist_ok=True)
            shutil.copytree(raw, keep_raw / g.name, dirs_exist_ok=True)
    size = sum(f.stat().st_size for f in g.bag.iterdir())
    print(f"{g.name}: wrote {g.bag.relative_to(REPO)} ({size / 1024:.0f} KiB, "
          f"{', '.join(f'{k}={v}' for k, v in counts.items())})", flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] not in ("generate", "decimate", "-h", "--help"):
        argv.insert(0, "generate")
    ap = argparse.ArgumentParser(prog="make_golden_bags.py",
                                 description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    gen = sub.add_parser("generate", help="record and write tests/data/ (the default)")
    gen.add_argument("--example", nargs="+", choices=sorted(GOLDEN | ROBOT_GOLDEN),
                     default=sorted(GOLDEN | ROBOT_GOLDEN))
    gen.add_argument("--keep-raw", type=Path, default=None,
                     help="also keep the full recordings in this directory")
    gen.add_argument("--attempts", type=int, default=3,
                     help="record again when the recorder lost samples (default: %(default)s)")
    dec = sub.add_parser("decimate", help="the decimation step alone: SRC bag -> DST bag")
    dec.add_argument("src", type=Path)
    dec.add_argument("dst", type=Path)
    dec.add_argument("--every", type=int, required=True)
    dec.add_argument("--topics", nargs="+", default=None)
    args = ap.parse_args(argv)
    try:
        if args.cmd == "decimate":
            counts = decimate(args.src, args.dst, args.every, args.topics)
            print(f"decimate: {args.dst}: {counts}")
        else:
            for key in args.example:
                make((GOLDEN | ROBOT_GOLDEN)[key], args.keep_raw, args.attempts)
    except (RuntimeError, ValueError, AssertionError) as exc:
        print(f"make_golden_bags: error: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
