"""Setpoints and trajectories: the reference r(t) for x1 and the law on the error.

For the chain x_i' = x_(i+1), x_n' = a.x + u, a reference r(t) with derivatives
r', ..., r^(n) gives the error e_i = x_i - r^(i-1) and the law

.. math::

    u = -a\\cdot x + r^{(n)} - \\phi_n(e, \\tau),

with tau the time since the current *segment* began: mu = 1/(tp - tau), the guard, the
switch at tau = tp and the post-tp law all count in tau.  The error then obeys the
regulation loop of the paper, e_n' = -phi_n(e, tau), so every segment reaches e = 0 at
its start + tp as the regulation case does from the shifted initial state e(start).
The sliding-mode law builds s on e (its bound dbar stays a bound on |F(x, t)|, so it is
evaluated on x); output feedback runs the same law on xhat - r (the observer does not
change).  A setpoint is a reference with zero derivatives.  Only a law whose
:class:`pt_core.control.LawSpec` says ``tracks`` (a :class:`pt_core.control.TrackingLaw`)
takes a reference.

Where the segments come from (the latest start wins):

* ``reference.setpoint``: the setpoint from t = 0 (default 0: regulation, as the paper);
  a change at run time (``ros2 param set``, ``changes=`` of
  :func:`pt_core.simulate.simulate_sampled`) begins a new segment at the next sample;
* ``reference.times`` / ``reference.values``: segment j begins at the first sample
  t_k >= times[j] with setpoint values[j];
* ``reference.sine.*``: r = offset + amplitude sin(2 pi frequency t + phase) from t = 0,
  derivatives exact (the four-cycle of sin and cos);
* a streamed trajectory (the controller's ``reference`` topic, :class:`ReferenceStream`):
  a stream begins a segment at the first sample at which one of its samples is due; a
  new stream (a sample more than ``reference.stream_gap`` after the previous one) begins
  another.

With nothing but the default setpoint 0 the controller is the bare law, bit for bit
(:func:`with_reference` returns it unchanged).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass
from typing import Any, Mapping, Optional, Sequence

from . import registry
from .control import ControlOutput, check_state_length, saturate
from .params import ParamSpec

__all__ = ["PARAMS", "SETPOINT", "TIMES", "VALUES", "SINE_AMPLITUDE", "SINE_FREQUENCY",
           "SINE_OFFSET", "SINE_PHASE", "STREAM_GAP", "Segment", "Reference",
           "ReferenceStream", "Tracking", "with_reference", "continue_controller",
           "first_sample_at", "stream_labels", "check_reference", "is_trivial",
           "reference_along", "untracked_cause"]

SETPOINT = ParamSpec("reference.setpoint", "double", 0.0,
                     "Setpoint of x1 from t = 0 (0 = regulate to 0, as the paper); a change at "
                     "run time begins a new segment (tau = 0) at the next sample.",
                     lo=-1e9, hi=1e9)
TIMES = ParamSpec("reference.times", "double_array", [],
                  "Setpoint schedule: segment j begins at the first sample t_k >= times[j] "
                  "(strictly increasing, >= 0; tau counts from that sample).")
VALUES = ParamSpec("reference.values", "double_array", [],
                   "Setpoint schedule: the setpoint of segment j (same length as "
                   "reference.times).")
SINE_AMPLITUDE = ParamSpec("reference.sine.amplitude", "double", 0.0,
                           "Sine reference r = offset + amplitude sin(2 pi frequency t + phase) "
                           "from t = 0, exact derivatives (0 = none).", lo=0.0, hi=1e9)
SINE_FREQUENCY = ParamSpec("reference.sine.frequency", "double", 0.0,
                           "Frequency of the sine reference (Hz).", lo=0.0, hi=1e4)
SINE_OFFSET = ParamSpec("reference.sine.offset", "double", 0.0,
                        "Offset of the sine reference.", lo=-1e9, hi=1e9)
SINE_PHASE = ParamSpec("reference.sine.phase", "double", 0.0,
                       "Phase of the sine reference (rad).", lo=-1e3, hi=1e3)
STREAM_GAP = ParamSpec("reference.stream_gap", "double", 0.5,
                       "A reference topic sample more than this many seconds (sample time) "
                       "after the previous one begins a new stream, and a new segment.",
                       lo=0.0, lo_open=True, hi=1e9)
#: The controller's reference parameters.
PARAMS = (SETPOINT, TIMES, VALUES, SINE_AMPLITUDE, SINE_FREQUENCY, SINE_OFFSET, SINE_PHASE,
          STREAM_GAP)


def first_sample_at(t: float, rate_hz: Optional[float]) -> float:
    """The first sample time k / rate_hz >= t (t itself without a sample grid)."""
    if rate_hz is None:
        return t
    k = max(0, math.ceil(t * rate_hz))
    while k > 0 and (k - 1) / rate_hz >= t:
        k -= 1
    while k / rate_hz < t:
        k += 1
    return k / rate_hz


def stream_labels(n: int, derivatives: bool) -> list[str]:
    """Layout labels of a ``reference`` message: ``t,r`` or ``t,r,r_d1,...,r_dn``."""
    return ["t", "r"] + ([f"r_d{i}" for i in range(1, n + 1)] if derivatives else [])


def untracked_cause(law_name: str) -> Optional[str]:
    """None when the law ``law_name`` tracks a reference; else why a reference for it is
    refused, ``"law_<name>_cannot_track"`` (the controller drops a ``reference`` topic
    sample with this cause; :func:`check_reference` refuses ``reference.*`` by the same rule).
    """
    return None if registry.law(law_name).tracks else f"law_{law_name}_cannot_track"


def check_reference(p: Mapping[str, Any]) -> None:
    """The rules between the reference parameters (each value is checked by its spec).

    Raises
    ------
    ValueError
        Naming the parameter and the rule: equal lengths, times strictly increasing and
        >= 0, a sine with a schedule or a setpoint, a reference with a law that does not
        track one.
    """
    times, values = list(p["reference.times"]), list(p["reference.values"])
    if len(times) != len(values):
        raise ValueError(f"reference.values: must have the same length as reference.times "
                         f"({len(times)}), got {len(values)}")
    for i, ti in enumerate(times):
        if not (math.isfinite(ti) and ti >= 0.0):
            raise ValueError(f"reference.times: entries must be finite and >= 0, got "
                             f"times[{i}] = {ti}")
        if i and not ti > times[i - 1]:
            raise ValueError(f"reference.times: must be strictly increasing, got times[{i}] = "
                             f"{ti} after {times[i - 1]}")
    if p["reference.sine.amplitude"] > 0.0 and (times or p["reference.setpoint"] != 0.0):
        raise ValueError("reference.sine.amplitude: a sine reference excludes reference.times "
                         "and a start-up reference.setpoint (give one source)")
    if not is_trivial(p) and untracked_cause(p["law"]) is not None:
        tracking = [name for name, spec in registry.LAWS.items() if spec.tracks]
        raise ValueError(f"reference: law {p['law']!r} does not track a reference (one of "
                         f"{tracking}); leave reference.* at their defaults")


def is_trivial(p: Mapping[str, Any]) -> bool:
    """Whether the parameters ask for regulation to 0 only (the paper's problem)."""
    return (p["reference.setpoint"] == 0.0 and not p["reference.times"]
            and p["reference.sine.amplitude"] == 0.0)


@dataclass
class Segment:
    """One segment of the reference: from ``start`` on, tau = t - start.

    ``source`` is ``"setpoint"`` (``value``: the setpoint), ``"sine"`` or ``"stream"``
    (``value``: the time of the stream's first sample); ``start`` is None while it waits
    for its first sample.
    """

    start: Optional[float]
    source: str
    value: float = 0.0
    runtime: bool = False


class ReferenceStream:
    """Samples of a streamed trajectory (the controller's ``reference`` topic).

    Parameters
    ----------
    n : int
        System order: a sample carries r and, optionally, r' .. r^(n).
    gap : float
        A sample more than this after the previous one begins a new stream.
    """

    def __init__(self, n: int, gap: float) -> None:
        self.n = n
        self.gap = gap
        self.t: list[float] = []
        self.r: list[tuple[float, ...]] = []
        self.streams = 0

    def add(self, t: float, values: Sequence[float]) -> bool:
        """Append a sample ``(r)`` or ``(r, r'..r^(n))``; True when it begins a new stream.

        Raises
        ------
        ValueError
            For a sample time not after the previous one, or a wrong number of values.
        """
        if len(values) not in (1, self.n + 1):
            raise ValueError(f"reference: expected r or r, r_d1..r_d{self.n}, got "
                             f"{len(values)} values")
        new = not self.t or t - self.t[-1] > self.gap
        if self.t and t <= self.t[-1]:
            raise ValueError(f"reference: sample time {t} not after {self.t[-1]}")
        vals = tuple(float(v) for v in values) + (0.0,) * (self.n + 1 - len(values))
        if new:  # the previous stream's samples stay: its last one holds until this is due
            self.streams += 1
        self.t.append(t)
        self.r.append(vals)
        return new

    def at(self, t: float) -> Optional[tuple[float, ...]]:
        """``(r, r'..r^(n))`` of the sample with the latest time <= t (None: none yet).

        Samples older than the one returned are forgotten.
        """
        i = bisect.bisect_right(self.t, t) - 1
        if i < 0:
            return None
        if i > 0:
            del self.t[:i], self.r[:i]
        return self.r[0]


class Reference:
    """r(t), r'(t), ..., r^(n)(t) and the segment start, from the controller's parameters.

    Parameters
    ----------
    n : int
        System order.
    p : mapping
        The controller's resolved parameters (``reference.*``, ``rate_hz``).
    continuous : bool
        Segments begin at the scheduled times themselves (no sample grid), for
        :func:`pt_core.simulate.simulate_continuous`.
    """

    def __init__(self, n: int, p: Mapping[str, Any], continuous: bool = False) -> None:
        self.n = n
        self.rate = None if continuous else float(p["rate_hz"])
        self.p = {s.name: p[s.name] for s in PARAMS}
        self.p["rate_hz"] = p["rate_hz"]
        amp = p["reference.sine.amplitude"]
        first = Segment(0.0, "sine") if amp > 0.0 else \
            Segment(0.0, "setpoint", p["reference.setpoint"])
        self.segments: list[Segment] = [first] + [
            Segment(first_sample_at(tj, self.rate), "setpoint", vj)
            for tj, vj in zip(p["reference.times"], p["reference.values"])]
        # no sorting: of two segments with the same start the later in this list wins
        self._w = 2.0 * math.pi * p["reference.sine.frequency"]
        self.stream = ReferenceStream(n, p["reference.stream_gap"])
        self._last = self.segments[0]
        #: a segment forced for every t (the continuous reference, one interval at a time)
        self.pin: Optional[Segment] = None

    # -- events at run time ---------------------------------------------------------------
    def set_setpoint(self, value: float) -> None:
        """A new segment with setpoint ``value`` from the next sample on."""
        self.segments.append(Segment(None, "setpoint", float(value), runtime=True))

    def add_stream_sample(self, t: float, values: Sequence[float]) -> None:
        """A sample of a streamed trajectory; a new stream begins a new segment once due."""
        if self.stream.add(t, values):  # a stream segment's value: its first sample time
            self.segments.append(Segment(None, "stream", t, runtime=True))

    def carry_from(self, old: "Reference") -> None:
        """Keep the run-time segments and the stream of ``old`` (a rebuild for another
        parameter change must not begin a segment).
        """
        self.segments += [s for s in old.segments if s.runtime]
        self.stream = old.stream
        self._last = old._last

    # -- evaluation -------------------------------------------------------------------------
    def segment(self, t: float) -> Segment:
        """The segment in force at sample time t (pending ones begin at t)."""
        if self.pin is not None:
            return self.pin
        best = None
        for s in self.segments:
            if s.start is None:
                if s.source == "stream" and t < s.value:
                    continue  # its first sample is not due yet
                s.start = t
            if s.start <= t and (best is None or s.start >= best.start):
                best = s
        self._last = best if best is not None else self._last
        return self._last

    def values(self, seg: Segment, t: float) -> tuple[float, ...]:
        """``(r, r', ..., r^(n))`` at t in segment ``seg``."""
        n = self.n
        if seg.source == "setpoint":
            return (seg.value,) + (0.0,) * n
        if seg.source == "stream":
            r = self.stream.at(t)
            return r if r is not None else (0.0,) * (n + 1)
        p = self.p
        A, w, ph = p["reference.sine.amplitude"], self._w, p["reference.sine.phase"]
        s, c = math.sin(w * t + ph), math.cos(w * t + ph)
        cyc = (s, c, -s, -c)
        return tuple((p["reference.sine.offset"] if i == 0 else 0.0) + A * w ** i * cyc[i % 4]
                     for i in range(n + 1))

    def breaks(self, t_end: float) -> list[float]:
        """The scheduled segment starts in (0, t_end) (where the reference may jump)."""
        return [s.start for s in self.segments if s.start is not None and 0.0 < s.start < t_end]


class Tracking:
    """A law that tracks (:class:`pt_core.control.TrackingLaw`) on the error
    e = x - (r, r', .., r^(n-1)), in tau.

    Parameters
    ----------
    law : TrackingLaw
        The law as built from the same parameters (its tp, guard, gains, u_max).
    reference : Reference

    Attributes
    ----------
    last_segment, last_r : Segment, tuple
        The segment and ``(r, .., r^(n))`` of the last evaluation (for reports).
    """

    def __init__(self, law, reference: Reference) -> None:
        self.law = law
        self.n = law.n
        self.reference = reference
        self.u_max = law.u_max
        self.last_segment: Optional[Segment] = None
        self.last_r: tuple[float, ...] = (0.0,) * (self.n + 1)

    def __getattr__(self, name: str):
        # tp, schedule, gains...: the wrapped law's (only called for names Tracking lacks)
        if name == "law":
            raise AttributeError(name)
        return getattr(self.law, name)

    def compute(self, t: float, x: Sequence[float]) -> ControlOutput:
        """The law's ``error_law`` at tau, e (NTV: u = -a.x + r^(n) - phi_n(e, tau)), with
        the actuator limit.
        """
        check_state_length(x, self.n)
        ref = self.reference
        seg = ref.segment(t)
        r = ref.values(seg, t)
        self.last_segment, self.last_r = seg, r
        tau = t - seg.start
        e = tuple(xi - ri for xi, ri in zip(x, r))
        phase, mu, u_raw = self.law.error_law(tau, e, x, r[self.n])
        return ControlOutput(saturate(u_raw, self.u_max), phase, mu, u_raw)

    def compute_batch(self, t: float, x):
        """Not defined: a batch of states shares no segment history."""
        raise ValueError("reference: simulate_batch runs regulation only (no reference.*)")

    def continuous(self) -> "Tracking":
        """The same law with segments at the scheduled times (no sample grid)."""
        ref = Reference(self.n, self.reference.p, continuous=True)
        return Tracking(self.law, ref)


def with_reference(law, p: Mapping[str, Any]):
    """``law`` itself for regulation to 0, else a :class:`Tracking` of it."""
    check_reference(p)
    if is_trivial(p):
        return law
    return Tracking(law, Reference(law.n, p))


def continue_controller(old, new, old_p: Mapping[str, Any], new_p: Mapping[str, Any]):
    """The controller after a parameter change, as the next sample must see it.

    ``new`` is built from ``new_p`` (:func:`pt_core.config.build_controller`); the
    run-time segments of ``old`` carry over, and a changed ``reference.setpoint`` begins a
    new segment at the next sample.  A change of the schedule or the sine starts them over
    (from the episode start, as written in the file).
    """
    changed = new_p["reference.setpoint"] != old_p["reference.setpoint"]
    old_ref = old.reference if isinstance(old, Tracking) else None
    has_runtime = old_ref is not None and any(s.runtime for s in old_ref.segments)
    if not (changed or has_runtime):
        return new
    if not isinstance(new, Tracking):
        new = Tracking(new, Reference(new.n, new_p))
    if old_ref is not None and old_ref.p["reference.times"] == new_p["reference.times"] and \
            old_ref.p["reference.values"] == new_p["reference.values"]:
        new.reference.carry_from(old_ref)
    if changed:
        new.reference.set_setpoint(new_p["reference.setpoint"])
    return new



def reference_along(p: Mapping[str, Any], t: Sequence[float]):
    """``(ref, segment_start)`` of the parameters' reference at the sample times ``t``.

    For a recorded run (the demo, a bag) whose reference came from the parameter file
    only: ``ref`` (N, n) holds r .. r^(n-1), so that the error is ``x - ref``.  None, None
    for regulation to 0.
    """
    import numpy as np

    check_reference(p)
    if is_trivial(p):
        return None, None
    n = int(p["order"])
    ref = Reference(n, p)
    R, S = np.zeros((len(t), n)), np.zeros(len(t))
    for k, tk in enumerate(t):
        seg = ref.segment(float(tk))
        R[k], S[k] = ref.values(seg, float(tk))[:n], seg.start
    return R, S
