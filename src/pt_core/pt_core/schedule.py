"""The phase switch at tp (Remark 3) and the guard of the sampled-data loop.

Remark 3 runs the prescribed-time law (r = 1) on [0, tp) and the asymptotic
law (r = 0) from tp on.  In a sampled loop the gain mu = 1/(tp - t) of the
last samples before tp is huge (the linearised sampled loop of Example 1 is
locally unstable in its last ~8 samples at 1 kHz, see
``shared/numerics_near_tp.md``), so the switch takes two guard settings:

``switch_before`` (s, >= 0)
    switch to the post-tp law at ``tp - switch_before`` instead of tp;
``freeze_before`` (s, >= 0)
    before the switch, evaluate the prescribed-time law at
    ``min(t, tp - freeze_before)``: mu (and all its derivatives in the
    Taylor recursion) is capped at ``1 / freeze_before``.

With both zero the law is the paper's, except that mu is still capped at
:data:`MU_HARD_CAP` so that no value is ever Inf or NaN, for any t.
"""

from __future__ import annotations

from dataclasses import dataclass

from .params import ParamSpec

__all__ = ["PHASE_PRESCRIBED", "PHASE_POST", "PHASE_ASYMPTOTIC", "PHASE_NAMES",
           "MU_HARD_CAP", "PhaseSchedule", "TP", "GUARD_SWITCH", "GUARD_FREEZE", "GUARD_DOC",
           "guard_specs"]

PHASE_PRESCRIBED = 0  #: prescribed-time law, t < switch time
PHASE_POST = 1        #: post-tp law (Remark 3 / Remark 6), t >= switch time
PHASE_ASYMPTOTIC = 2  #: r = 0 law used for all t (Theorem 1, 1))
PHASE_NAMES = {PHASE_PRESCRIBED: "prescribed_time", PHASE_POST: "post_tp",
               PHASE_ASYMPTOTIC: "asymptotic"}

#: Largest mu ever used when no freeze is configured (tp - t >= 1e-9 s).
MU_HARD_CAP = 1e9

GUARD_DOC = ("Guard of the sampled loop near the singular time (docs/usage.md, 'The singular "
             "gain'): ")
TP = ParamSpec("tp", "double", 6.0, "Prescribed time tp (s since the episode start).",
               lo=0.0, lo_open=True, hi=1e9)


def guard_specs(switch: str, freeze: str) -> tuple[ParamSpec, ParamSpec]:
    """``guard.switch_before`` and ``guard.freeze_before`` of a node with a singular time.

    The rule is the same for the controller (tp) and the observer (T): seconds >= 0, and
    :class:`PhaseSchedule` requires each < the singular time; ``switch`` and ``freeze`` end
    the descriptions with what the guard does in that node.
    """
    return (ParamSpec("guard.switch_before", "double", 0.0, GUARD_DOC + switch,
                      lo=0.0, hi=1e9),
            ParamSpec("guard.freeze_before", "double", 0.01, GUARD_DOC + freeze,
                      lo=0.0, hi=1e9))


#: The controller's guard.
GUARD_SWITCH, GUARD_FREEZE = guard_specs(
    "switch to the post-tp law this many seconds before tp.",
    "evaluate the prescribed-time law at min(t, tp - freeze_before) (caps mu at "
    "1/freeze_before).")


@dataclass(frozen=True)
class PhaseSchedule:
    """When to switch laws and which mu to use before the switch.

    Parameters
    ----------
    tp : float
        Prescribed time (s since the episode start), > 0.
    switch_before : float
        Switch to the post-tp law this many seconds before tp.
    freeze_before : float
        Freeze mu at its value this many seconds before tp.
    prefix : str
        Parameter namespace for error messages.
    time_name : str
        Name of the singular time in error messages (``"T"`` for the observer).
    """

    tp: float
    switch_before: float = 0.0
    freeze_before: float = 0.0
    prefix: str = "guard"
    time_name: str = "tp"

    def __post_init__(self) -> None:
        tp = TP.check(self.tp, where=self.time_name)
        sb = GUARD_SWITCH.check(self.switch_before, where=f"{self.prefix}.switch_before")
        fb = GUARD_FREEZE.check(self.freeze_before, where=f"{self.prefix}.freeze_before")
        if sb >= tp:
            raise ValueError(f"{self.prefix}.switch_before: must be < {self.time_name} = {tp}, "
                             f"got {sb}")
        if fb >= tp:
            raise ValueError(f"{self.prefix}.freeze_before: must be < {self.time_name} = {tp}, "
                             f"got {fb}")
        object.__setattr__(self, "tp", tp)
        object.__setattr__(self, "switch_before", sb)
        object.__setattr__(self, "freeze_before", fb)
        # derived constants, read on every sample by the laws' hot paths
        object.__setattr__(self, "_switch_time", tp - sb)
        object.__setattr__(self, "_mu_cap", 1.0 / fb if fb > 0.0 else MU_HARD_CAP)

    @property
    def switch_time(self) -> float:
        """Time from which the post-tp law runs."""
        return self._switch_time

    @property
    def mu_cap(self) -> float:
        """Largest mu used before the switch."""
        return self._mu_cap

    def phase(self, t: float) -> int:
        """:data:`PHASE_PRESCRIBED` before the switch time, else :data:`PHASE_POST`."""
        return PHASE_PRESCRIBED if t < self._switch_time else PHASE_POST

    def mu(self, t: float) -> float:
        """mu = 1/(tp - t) at the guarded evaluation time, in (0, mu_cap]."""
        rest = self.tp - t
        cap = self._mu_cap
        if rest * cap <= 1.0:
            return cap
        return 1.0 / rest
