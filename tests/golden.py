"""The golden bags of ``tests/data/`` and the sample-by-sample comparison against them.

The golden bags are recorded by ``tools/make_golden_bags.py`` (``make golden``) from
lockstep runs of the real nodes with the project's ``record_node``; next to each bag
``tests/data/<name>/`` lies the exact parameter file it was recorded with,
``tests/data/<name>.yaml``.

:func:`assert_samples_equal` is the comparison the golden tests use: values matched by
sample time (``data[0]`` of the wire convention), relative tolerance, and on failure an
``AssertionError`` naming the first diverging sample (index, sample time, field, recorded
value, replayed value, relative difference), so that a change in any law shows up as a
readable diff.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "tests" / "data"


@dataclass(frozen=True)
class Golden:
    """One golden bag: ``DATA/<name>/`` and its parameter file ``DATA/<name>.yaml``."""

    name: str
    base: str              #: parameter file of src/pt_bringup/config it derives from
    topics: tuple[str, ...]
    every: int             #: decimation: every ``every``-th sample is kept
    uses_observer: bool
    changes: tuple = ()    #: (section, {param: value}) changes to ``base``
    about: str = ""
    robot: bool = False    #: a MuJoCo robot file (pt_core.robot), not a plant loop

    @property
    def bag(self) -> Path:
        return DATA / self.name

    @property
    def params(self) -> Path:
        return DATA / f"{self.name}.yaml"


GOLDEN = {
    "1": Golden(
        "golden_example1_ntv", "example1_ntv", ("state", "control"), 10, False,
        about="Example 1 (Theorem 1, k = 6, tp = 6) recorded in full at 1 kHz for 10 s, "
              "then every 10th sample of state and control kept (the law is memoryless)"),
    "2": Golden(
        "golden_example2_output_feedback_200hz", "example2_output_feedback",
        ("output", "state_estimate", "control"), 1, True,
        changes=(("/**", {"rate_hz": 200.0}), ("plant", {"duration": 6.0}),
                 ("observer", {"guard.freeze_before": 0.05}),
                 ("controller", {"guard.freeze_before": 0.05})),
        about="Example 2 (Lemma 2 observer + Theorem 2) at 200 Hz for 6 s with "
              "guard.freeze_before 0.05 s for observer and controller; output, control and "
              "state_estimate, every sample (the observer is stateful)"),
    "3": Golden(
        "golden_example3_smc_tp2", "example3_smc_tp2", ("state", "control"), 10, False,
        about="Example 3 (Theorem 3, tp = 2, persistent disturbance F) recorded in full at "
              "1 kHz for 8 s, then every 10th sample of state and control kept"),
}


#: The golden bag of a MuJoCo robot (tests/test_mujoco_robot.py replays it).
ROBOT_GOLDEN = {
    "arm": Golden(
        "golden_robot_arm_mujoco", "robot_arm_mujoco",
        ("joint1/state", "joint1/control", "joint2/state", "joint2/control"), 2, False,
        robot=True,
        about="the two-link MuJoCo arm with computed torque, both joints to their setpoints "
              "in tp = 2 s, lockstep at 200 Hz for 3 s; every 2nd sample of each joint's "
              "state and control kept (the laws are memoryless within a segment)"),
}


def samples_of_bag(bag: Path | str, topic: str) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """``(t, values, labels)`` of a bag topic (labels without ``t``), one sample per sample
    time; a time repeated with other values is an error (``ArrayTopic.unique(strict=True)``).
    """
    from pt_bag.bag_io import read_array
    arr = read_array(bag, topic)
    t, v = arr.unique(strict=True)
    return t, v, arr.labels[1:]


def _fmt_times(t: np.ndarray, limit: int = 5) -> str:
    items = ", ".join(repr(float(x)) for x in t[:limit])
    return items + (f", ... ({t.size} in all)" if t.size > limit else "")


def assert_samples_equal(recorded_t, recorded, replayed_t, replayed, *, rtol: float = 1e-12,
                         what: str = "samples", labels: Sequence[str] | None = None) -> None:
    """Require replayed samples to equal recorded ones, sample by sample, matched by time.

    Parameters
    ----------
    recorded_t, recorded
        Sample times ``(N,)`` and values ``(N, M)`` from the golden bag.
    replayed_t, replayed
        The same of the fresh run (any order; each time at most once).
    rtol
        Relative tolerance: ``|replayed - recorded| <= rtol * |recorded|`` (a recorded 0
        must be replayed exactly; NaN never matches).
    what, labels
        Topic name and field names, for the message.

    Raises
    ------
    AssertionError
        A recorded sample time has no replayed sample (or the reverse), or a value differs:
        the message names the first diverging sample -- its index in the recording, its
        sample time, the field, recorded and replayed values (``repr``, all digits) and
        the relative difference -- and how many samples differ in all.
    """
    rt = np.asarray(recorded_t, dtype=float)
    rv = np.asarray(recorded, dtype=float).reshape(rt.size, -1)
    pt = np.asarray(replayed_t, dtype=float)
    pv = np.asarray(replayed, dtype=float).reshape(pt.size, -1)
    if rt.size == 0:
        raise AssertionError(f"{what}: the recording has no samples")
    order = np.argsort(pt, kind="stable")
    pt, pv = pt[order], pv[order]
    if np.any(np.diff(pt) == 0):
        raise AssertionError(f"{what}: replayed sample times repeat: "
                             f"{_fmt_times(pt[1:][np.diff(pt) == 0])}")
    missing = ~np.isin(rt, pt)
    if missing.any():
        i = int(np.nonzero(missing)[0][0])
        raise AssertionError(
            f"{what}: {int(missing.sum())} of {rt.size} recorded samples were not replayed; "
            f"first missing: index {i}, t = {float(rt[i])!r}; "
            f"missing times: {_fmt_times(rt[missing])}")
    extra = ~np.isin(pt, rt)
    if extra.any():
        raise AssertionError(f"{what}: {int(extra.sum())} replayed samples have times the "
                             f"recording lacks: {_fmt_times(pt[extra])}")
    if pv.shape[1] != rv.shape[1]:
        raise AssertionError(f"{what}: recorded samples have {rv.shape[1]} values, replayed "
                             f"{pv.shape[1]}")
    pv = pv[np.searchsorted(pt, rt)]
    with np.errstate(divide="ignore", invalid="ignore"):
        diff = np.abs(pv - rv)
        rel = np.where(diff == 0, 0.0, diff / np.abs(rv))
    bad = ~(rel <= rtol)  # NaN counts as bad
    if not bad.any():
        return
    rows = np.nonzero(bad.any(axis=1))[0]
    i = int(rows[0])
    j = int(np.nonzero(bad[i])[0][0])
    names = list(labels) if labels is not None else [f"v{k + 1}" for k in range(rv.shape[1])]
    field = names[j] if j < len(names) else f"v{j + 1}"
    raise AssertionError(
        f"{what} differs from the recording at sample index {i} of {rt.size} "
        f"(t = {float(rt[i])!r} s), field {field}: recorded {float(rv[i, j])!r}, "
        f"replayed {float(pv[i, j])!r}, "
        f"relative difference {rel[i, j]:.3e} > {rtol:g}; "
        f"{rows.size} of {rt.size} samples differ, the largest relative difference is "
        f"{np.nanmax(np.where(np.isnan(rel), np.inf, rel)):.3e}")
