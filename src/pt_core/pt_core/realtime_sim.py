"""The real-time loop of the nodes, simulated with injected timing (no ROS, no wall clock).

:func:`simulate_realtime` runs what the nodes do in real time, event by event, with the
times drawn from a :class:`RealtimeTiming`: the plant's ticks at ``k / rate_hz`` plus a
lateness (a tick later than whole periods integrates the missed ones first with the
control held, as the plant node does to keep wall time), the delivery of every message,
the time each callback takes, and stalls of the whole machine (a descheduled VM).  The
controller runs :class:`pt_core.predict.LatencyCompensator` and the observer integrates
with the controls of :class:`pt_core.predict.AppliedControls`, the very classes of the
nodes; each input topic keeps only its newest sample, as the nodes' real-time
subscriptions do.  It is how the latency compensation is measured against no prediction
on the paper's examples with delays and jitter that a test can repeat exactly.
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
import numpy as np

from .config import ClosedLoopConfig, build_controller, build_observer, build_plant
from .simulate import sample_index, simulate_sampled
from .predict import (PLAN_STEPS, SETTLE, AppliedControls, ControlPlanner, HeldControl,
                      LatencyCompensator, compensation_mode, held_by_stamp, observe_over)

__all__ = ["RealtimeTiming", "RealtimeRun", "simulate_realtime"]


@dataclass
class RealtimeTiming:
    """How long things take (s): each draw is ``base + Exp(mean)``, plus with probability
    ``p_slow`` an extra ``Exp(slow)``; machine stalls come at ``stall_rate`` per second and
    last ``Exp(stall_mean)``, and at the times ``stalls`` gives: nothing runs during one.

    Attributes
    ----------
    hop : (float, float)
        Delivery of one message from one node to another.
    compute : (float, float)
        One callback of the observer or the controller.
    tick : (float, float)
        Lateness of a plant tick after its deadline.
    p_slow, slow : float
        Occasional extra delay of any draw (preemption).
    stall_rate, stall_mean : float
        Machine stalls at random.
    stalls : tuple of (float, float)
        Machine stalls ``(start, end)`` (s of the episode) besides the random ones.
    seed : int
        Of the random generator: the same seed, the same timing.
    """

    hop: tuple = (1e-4, 1e-4)
    compute: tuple = (5e-5, 5e-5)
    tick: tuple = (2e-5, 5e-5)
    p_slow: float = 0.0
    slow: float = 1e-3
    stall_rate: float = 0.0
    stall_mean: float = 2e-3
    stalls: tuple = ()
    seed: int = 0


class _Clock:
    """The random times of one run."""

    def __init__(self, timing: RealtimeTiming, duration: float) -> None:
        self.t = timing
        self.rng = np.random.default_rng(timing.seed)
        self.stalls: list[tuple[float, float]] = []
        now = 0.0
        while timing.stall_rate > 0.0 and now < duration + 1.0:
            now += self.rng.exponential(1.0 / timing.stall_rate)
            self.stalls.append((now, now + self.rng.exponential(timing.stall_mean)))
        for a, b in timing.stalls:
            if not (math.isfinite(a) and math.isfinite(b) and 0.0 <= a <= b):
                raise ValueError(f"stalls: ({a}, {b}) is not an interval of times >= 0")
        self.stalls = sorted(self.stalls + [(float(a), float(b)) for a, b in timing.stalls])

    def defer(self, when: float) -> float:
        """``when``, or the end of the stalls it falls into (two may overlap: the end of
        one can be inside the next).
        """
        for a, b in self.stalls:
            if a > when:
                break
            if when < b:
                when = b
        return when

    def draw(self, base_mean: tuple) -> float:
        base, mean = base_mean
        v = base + self.rng.exponential(mean)
        if self.t.p_slow and self.rng.random() < self.t.p_slow:
            v += self.rng.exponential(self.t.slow)
        return v


@dataclass
class RealtimeRun:
    """A simulated real-time episode.

    Attributes
    ----------
    t, x : arrays
        Published samples (the sample times and states).
    caught_up : int
        Periods the plant integrated without publishing (late ticks).
    predicted : int
        Controls computed from a predicted input.
    """

    t: np.ndarray
    x: np.ndarray
    caught_up: int
    predicted: int

    def norm_before(self, t_end: float) -> float:
        """||x|| at the last published sample before ``t_end`` (tp)."""
        i = int(np.searchsorted(self.t, t_end)) - 1
        return float(np.linalg.norm(self.x[i]))


def simulate_realtime(cfg: ClosedLoopConfig, timing: RealtimeTiming, duration: float,
                      compensation: str = "auto", report: bool = True,
                      settle: int = SETTLE.default, periods: int = 0,
                      start: float = 0.0, plan_steps: int = PLAN_STEPS.default) -> RealtimeRun:
    """Run the real-time loop of ``cfg`` for ``duration`` s under ``timing``.

    Parameters
    ----------
    cfg : ClosedLoopConfig
        An example (the controller's ``latency.*`` parameters are taken from the
        arguments below).
    timing : RealtimeTiming
    duration : float
    compensation : str
        ``latency.compensation``: ``"auto"`` | ``"plan"`` | ``"none"`` | ``"model"`` (the
        plant takes plans as the plant node does, :class:`~pt_core.predict.HeldControl`).
    report : bool
        Whether the plant publishes ``applied_control`` (else the observer and the
        predictor use the controls' stamps).
    settle, periods : int
        Of :class:`~pt_core.predict.LatencyCompensator` (``latency.settle``,
        ``latency.periods``).
    plan_steps : int
        Of :class:`~pt_core.predict.ControlPlanner` (``latency.plan_steps``).
    start : float
        Begin in real time at this sample time, from the lockstep loop's state there
        (:func:`pt_core.simulate.simulate_sampled`; the observer from its estimate): a cheaper
        run of the part where the gains are large.
    """
    plant, x = build_plant(cfg.plant)
    law = build_controller(cfg.controller)
    obs = build_observer(cfg.observer) if cfg.uses_observer else None
    dt = 1.0 / cfg.plant["rate_hz"]
    k0 = sample_index(start, cfg.plant["rate_hz"])
    if k0:
        before = simulate_sampled(cfg, duration=start)
        x = before.x[k0].copy()
        if obs is not None:
            obs.reset(before.xhat[k0])
    clock = _Clock(timing, duration)
    compensation = compensation_mode(compensation, cfg.controller["feedback"])
    comp = LatencyCompensator(cfg.controller["system.a"], dt, periods, settle) \
        if compensation == "model" else None
    planner = ControlPlanner(cfg.controller["system.a"], cfg.plant["rate_hz"], plan_steps) \
        if compensation == "plan" else None
    events: list = []
    order = [0]
    last_arrival: dict = {}

    def push(when: float, what: str, data=None) -> None:
        if what in ("x", "y", "u", "plan", "u_obs", "applied", "applied_obs"):
            when = max(when, last_arrival.get(what, 0.0))   # one topic keeps its order
            last_arrival[what] = when
        order[0] += 1
        heapq.heappush(events, (when, order[0], what, data))

    # the plant's ticks: after a late one the timer's next deadline is the next period
    slot = k0
    while slot * dt < duration:
        when = clock.defer(slot * dt + clock.draw(timing.tick))
        push(when, "tick")
        slot = max(slot + 1, int(when / dt) + 1)

    plant_u = [HeldControl(u=before.u[k0 - 1] if k0 else 0.0)]
    k = [k0]
    published_t: list = []
    published_x: list = []
    caught = [0]
    ctl = {"busy": 0.0, "pending": None}
    ob = {"busy": 0.0, "pending": None, "t": None, "y": 0.0, "recent": [], "latest": None,
          "applied": AppliedControls(dt)}

    def tick(now: float) -> None:
        behind = int(now / dt - k[0])
        # catch up with the control held (a plan's entry of each period), as the plant node
        for _ in range(max(behind, 0)):
            x[:] = plant.step(x, plant_u[0].at(k[0] * dt, dt), k[0] * dt, dt)
            k[0] += 1
            caught[0] += 1
        t = k[0] * dt
        u = plant_u[0].at(t, dt)
        published_t.append(t)
        published_x.append(x.copy())
        # applied_control goes out first: it arrives with the sample, and is taken before it
        arrival = now + clock.draw(timing.hop)
        if obs is not None:
            if report:
                push(arrival, "applied_obs", (t, u))
                push(now + clock.draw(timing.hop), "applied", (t, u))
            push(arrival, "y", (t, float(plant.output(x, k[0], t))))
        else:
            if report:
                push(arrival, "applied", (t, u))
            push(arrival, "x", (t, x.tolist()))
        x[:] = plant.step(x, u, t, dt)
        k[0] += 1

    def control(start: float, t: float, xin: list) -> None:
        if planner is not None:
            def ev(tj, xj):
                out = law.compute(tj, tuple(xj))
                return out.u if math.isfinite(out.u) else 0.0
            plan = planner.plan(t, xin, ev)
            # the first entry goes out as a control at once, the plan a callback later
            ready = start + clock.draw(timing.compute)
            push(ready + clock.draw(timing.hop), "u", (t, plan[0]))
            if obs is not None:
                push(ready + clock.draw(timing.hop), "u_obs", (t, plan[0]))
            ready += clock.draw(timing.compute)
            push(ready + clock.draw(timing.hop), "plan", (t, plan))
            ctl["busy"] = ready
            push(ready, "ctl_free")
            return
        if comp is not None:
            cause = comp.arrived(t, start)
            pred = comp.predict(t, xin, start, cause)
            t_law, x_law = pred.t, pred.x
        else:
            t_law, x_law = t, xin
        out = law.compute(t_law, tuple(x_law))
        u = out.u if math.isfinite(out.u) else 0.0
        if comp is not None:
            comp.sent(t, pred, u)
        ready = start + clock.draw(timing.compute)
        push(ready + clock.draw(timing.hop), "u", (t, u))
        if obs is not None:
            push(ready + clock.draw(timing.hop), "u_obs", (t, u))
        ctl["busy"] = ready
        push(ready, "ctl_free")

    def observe(start: float, t: float, y: float) -> None:
        if ob["t"] is None:
            xhat = obs.xhat.tolist()
        else:
            pieces = ob["applied"].over(ob["t"], t) if report else None
            if pieces is None:
                pieces = [(ob["t"], t, held_by_stamp(ob["recent"], ob["t"], dt, ob["latest"]))]
            xhat = observe_over(obs, pieces, ob["t"], ob["y"], t, y).tolist()
        ob["t"], ob["y"] = t, y
        ready = start + clock.draw(timing.compute)
        push(ready + clock.draw(timing.hop), "x", (t, xhat))
        ob["busy"] = ready
        push(ready, "obs_free")

    def arrive(node: dict, when: float, data, run) -> None:
        if node["busy"] > when or node["pending"] is not None:
            node["pending"] = data             # newest only
        else:
            run(clock.defer(when), *data)

    def free(node: dict, when: float, run) -> None:
        if node["pending"] is not None and node["busy"] <= when:
            data, node["pending"] = node["pending"], None
            run(clock.defer(when), *data)

    while events:
        when, _, what, data = heapq.heappop(events)
        if what == "tick":
            tick(when)
        elif what in ("u", "plan"):
            held = plant_u[0]
            held = held.with_control(*data, when) if what == "u" else \
                held.with_plan(*data, when)
            plant_u[0] = held or plant_u[0]
        elif what == "applied":
            if comp is not None:
                comp.report(*data)
            if planner is not None:
                planner.report(*data)
        elif what == "applied_obs":
            ob["applied"].add(*data)
        elif what == "u_obs":
            ob["latest"] = data[1]
            ob["recent"] = (ob["recent"] + [data])[-16:]
        elif what == "x":
            arrive(ctl, when, data, control)
        elif what == "ctl_free":
            free(ctl, when, control)
        elif what == "y":
            arrive(ob, when, data, observe)
        elif what == "obs_free":
            free(ob, when, observe)
    return RealtimeRun(np.array(published_t), np.array(published_x), caught[0],
                       comp.predicted if comp is not None else
                       planner.planned if planner is not None else 0)
