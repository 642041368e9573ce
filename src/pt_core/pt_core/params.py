"""The parameters of the three nodes, ROS-free: names, types, defaults, rules.

This module is the single description of every parameter.  The ROS nodes
declare their parameters from it (with a ``ParameterDescriptor`` built from
each :class:`ParamSpec`), ``pt-sim`` reads the same ROS parameter YAML files
with :func:`load_params_file`, and both build their objects with the
``build_*`` functions of :mod:`pt_core.config`, so a rule is checked in one
place.

Parameter files use the standard ``ros__parameters`` form; a ``/**`` section
holds the parameters common to all nodes (``order``, ``system.a``,
``system.c``, ``rate_hz``, ``lockstep``)::

    /**:
      ros__parameters:
        order: 3
        rate_hz: 1000.0
    controller:
      ros__parameters:
        law: ntv
        ntv.k: 6.0
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping

import yaml

__all__ = ["ParamSpec", "NODE_SPECS", "NODES", "load_params_file", "parse_params",
           "resolve_params", "flatten", "is_ros_own"]

Default = Any  # a value, or a callable of the order n giving it


@dataclass(frozen=True)
class ParamSpec:
    """One parameter of one node.

    Attributes
    ----------
    name : str
        Dotted ROS parameter name.
    kind : {"int", "double", "bool", "string", "double_array"}
    default : value or callable
        Default value, or ``f(n)`` for order-dependent defaults.
    description : str
        Shown by ``ros2 param describe`` and in README.
    read_only : bool
        Structural: cannot change after start-up.
    lo, hi : float, optional
        Inclusive range, published as FloatingPointRange / IntegerRange.
    choices : tuple of str
        Allowed values of a string parameter.
    """

    name: str
    kind: str
    default: Default
    description: str
    read_only: bool = False
    lo: float | None = None
    hi: float | None = None
    choices: tuple = field(default_factory=tuple)

    def default_for(self, n: int) -> Any:
        """The default value for a system of order n."""
        return self.default(n) if callable(self.default) else self.default


def _doc(text: str):
    """Attach a README description to an order-dependent default."""
    def wrap(fn):
        fn.doc = text
        return fn
    return wrap


@_doc("zeros(n)")
def _zeros(n: int) -> list[float]:
    return [0.0] * n


@_doc("[1, 0, ..., 0]")
def _e1(n: int) -> list[float]:
    return [1.0] + [0.0] * (n - 1)


@_doc("(s+1)^n: [n, ..., 1]")
def _binomial_r(n: int) -> list[float]:
    # (s + 1)^n: a Hurwitz default for the observer's Lambda
    return [float(math.comb(n, i)) for i in range(1, n + 1)]


@_doc("(s+1)^(n-1)")
def _binomial_l(n: int) -> list[float]:
    return [float(math.comb(n - 1, i - 1)) for i in range(1, n)] or []


COMMON = [
    ParamSpec("order", "int", 3, "System order n (states x1..xn).", read_only=True, lo=1, hi=20),
    ParamSpec("system.a", "double_array", _zeros,
              "System vector a of eq. (1): x_n' = a.x + u + d (length n).", read_only=True),
    ParamSpec("system.c", "double_array", _e1,
              "Output vector c of eq. (1): y = c.x (length n).", read_only=True),
    ParamSpec("rate_hz", "double", 1000.0, "Sample rate of the loop (Hz).", read_only=True,
              lo=1.0, hi=100000.0),
    ParamSpec("lockstep", "bool", True,
              "True: the plant advances one sample only when the control computed for the "
              "current sample has arrived, and the observer and controller answer each input "
              "sample (deterministic closed loop); False: real time, every node works on its "
              "own rate_hz timer.", read_only=True),
    ParamSpec("qos.reliability", "string", "reliable",
              "Reliability of the data topics: reliable | best_effort (all nodes alike).",
              read_only=True, choices=("reliable", "best_effort")),
    ParamSpec("executor", "string", "events",
              "rclpy executor spinning the node: events (rclpy.experimental.EventsExecutor, "
              "1.3-1.5x the lockstep rate of the other; see docs/BENCHMARKS.md) | "
              "single_threaded (SingleThreadedExecutor).",
              read_only=True, choices=("events", "single_threaded")),
    ParamSpec("sched_priority", "int", 0,
              "Real-time scheduling of the node process: 0 = the OS default; 1-99 = SCHED_FIFO "
              "at this priority for all its threads (needs CAP_SYS_NICE; if refused the node "
              "warns and keeps the default). For real-time mode: in lockstep the loop is "
              "CPU-bound and FIFO nodes would starve other processes.",
              read_only=True, lo=0, hi=99),
]

STALE_ACTIONS = ("zero", "hold")

PLANT = COMMON + [
    ParamSpec("x0", "double_array", _zeros, "Initial state x(0) of each episode (length n)."),
    ParamSpec("substeps", "int", 4, "RK4 sub-steps per sample period.", lo=1, hi=10000),
    ParamSpec("duration", "double", 10.0,
              "Episode length (s); the plant stops advancing after it (0 = run forever).",
              lo=0.0, hi=1e9),
    ParamSpec("autostart", "bool", True,
              "Start the first episode as soon as a controller is connected; False: wait for "
              "a call of ~/reset (lets recorders and tests connect first).", read_only=True),
    ParamSpec("control_timeout", "double", 0.1,
              "Real time: apply stale_control when the last control is older than this "
              "(wall-clock s; 0 = never).", lo=0.0, hi=3600.0),
    ParamSpec("stale_control", "string", "zero",
              "Control applied while control is stale: zero | hold (the last value).",
              choices=STALE_ACTIONS),
    ParamSpec("lockstep_timeout", "double", 0.5,
              "Lockstep: re-publish the current sample if no control came within this many "
              "wall-clock seconds.", lo=0.001, hi=3600.0),
    ParamSpec("publish_clock", "bool", True,
              "Publish /clock (rosgraph_msgs/Clock) at every sample while a subscriber is "
              "matched, for use_sim_time.",
              read_only=True),
    ParamSpec("disturbance.type", "string", "none",
              "Matched disturbance d(x, t): none | example3 (Ex. 3's F) | sinusoids.",
              choices=("none", "example3", "sinusoids")),
    ParamSpec("disturbance.amplitudes", "double_array", [0.0],
              "Amplitudes A_j of sum_j A_j sin(w_j t + phi_j)."),
    ParamSpec("disturbance.frequencies", "double_array", [0.0],
              "Frequencies w_j (rad/s) of the sinusoids."),
    ParamSpec("disturbance.phases", "double_array", [0.0],
              "Phases phi_j (rad); ignored when disturbance.seed > 0 (phases drawn from the seed)."),
    ParamSpec("disturbance.seed", "int", 0, "0: use disturbance.phases; > 0: draw the phases uniformly in [0, 2 pi) from this seed.", lo=0, hi=2**31 - 1),
    ParamSpec("noise.type", "string", "none",
              "Output noise eta: none | sine (amplitude sin(frequency t + phase)) | gaussian.",
              choices=("none", "sine", "gaussian")),
    ParamSpec("noise.amplitude", "double", 0.0, "Amplitude of the sine noise."),
    ParamSpec("noise.frequency", "double", 0.0, "Frequency (rad/s) of the sine noise."),
    ParamSpec("noise.phase", "double", 0.0, "Phase (rad) of the sine noise."),
    ParamSpec("noise.std", "double", 0.0, "Standard deviation of the gaussian noise.", lo=0.0,
              hi=1e9),
    ParamSpec("noise.seed", "int", 0, "Seed of the gaussian noise (per sample).", lo=0,
              hi=2**31 - 1),
]

GUARD_DOC = ("Guard of the sampled loop near the singular time (see README, 'Guard'): ")

OBSERVER = COMMON + [
    ParamSpec("T", "double", 4.0, "Observer's prescribed time T (s); must be <= tp.",
              lo=0.0, hi=1e9),
    ParamSpec("m0", "int", 3, "Integer m0 >= 1 of Lemma 2 (decay mu1^-(m0+1)).", lo=1, hi=100),
    ParamSpec("r", "double_array", _binomial_r,
              "r_1..r_n: s^n + r1 s^(n-1) + ... + rn must be Hurwitz (Lambda = J - r e1^T)."),
    ParamSpec("xhat0", "double_array", _zeros, "Initial estimate xhat(0) (length n)."),
    ParamSpec("after_T", "string", "constant_gains",
              "Gains from T on: constant_gains (g = r) | open_loop (g = 0).",
              choices=("constant_gains", "open_loop")),
    ParamSpec("output_hold", "string", "linear",
              "Output between samples: linear (interpolate y_k-1 -> y_k) | zero (hold y_k-1).",
              choices=("linear", "zero")),
    ParamSpec("substeps", "int", 1, "RK4 sub-steps per sample period.", lo=1, hi=10000),
    ParamSpec("input_timeout", "double", 0.1,
              "Real time: report the control as stale when older than this (wall-clock s; "
              "the model keeps integrating with the last control; 0 = never).",
              lo=0.0, hi=3600.0),
    ParamSpec("guard.switch_before", "double", 0.0,
              GUARD_DOC + "switch to the after-T gains this many seconds before T.",
              lo=0.0, hi=1e9),
    ParamSpec("guard.freeze_before", "double", 0.01,
              GUARD_DOC + "freeze the time-varying gains at their value this many seconds "
              "before T.", lo=0.0, hi=1e9),
]

CONTROLLER = COMMON + [
    ParamSpec("law", "string", "ntv",
              "Control law: ntv (Theorem 1/2) | smc (Theorem 3) | linear (u = -Kx) | "
              "song2017 (baseline of Example 1).", read_only=True,
              choices=("ntv", "smc", "linear", "song2017")),
    ParamSpec("feedback", "string", "state",
              "Input topic: state (full state) | state_estimate (Theorem 2, observer).",
              read_only=True, choices=("state", "state_estimate")),
    ParamSpec("tp", "double", 6.0, "Prescribed time tp (s since the episode start).",
              lo=0.0, hi=1e9),
    ParamSpec("u_max", "double", 0.0, "Actuator limit |u| <= u_max (0 = none).", lo=0.0, hi=1e12),
    ParamSpec("input_timeout", "double", 0.1,
              "Real time: publish stale_action when the input is older than this (wall-clock "
              "s; 0 = never).", lo=0.0, hi=3600.0),
    ParamSpec("stale_action", "string", "zero",
              "Control published while the input is stale: zero | hold (the last value).",
              choices=STALE_ACTIONS),
    ParamSpec("guard.switch_before", "double", 0.0,
              GUARD_DOC + "switch to the post-tp law this many seconds before tp.",
              lo=0.0, hi=1e9),
    ParamSpec("guard.freeze_before", "double", 0.01,
              GUARD_DOC + "evaluate the prescribed-time law at min(t, tp - freeze_before) "
              "(caps mu at 1/freeze_before).", lo=0.0, hi=1e9),
    ParamSpec("ntv.r", "int", 1, "Exponent r of mu: 1 prescribed time (k > n), 0 asymptotic.",
              lo=0, hi=1),
    ParamSpec("ntv.k", "double", 6.0, "Gain k of Gamma = k mu^r H(z) before tp.", lo=0.0, hi=1e6),
    ParamSpec("ntv.k_post", "double", 1.0, "Gain of the r = 0 law used from tp on (Remark 3).",
              lo=0.0, hi=1e6),
    ParamSpec("ntv.h_a", "double", 1.0, "Shape a of h (eq. 2), 0 < b <= a.", lo=0.0, hi=1e6),
    ParamSpec("ntv.h_b", "double", 1.0, "Shape b of h (eq. 2), 0 < b <= a.", lo=0.0, hi=1e6),
    ParamSpec("ntv.allow_low_gain", "bool", False,
              "Accept k <= n with r = 1 (outside Theorem 1)."),
    ParamSpec("smc.k", "double", 3.0, "Gain k of Theorem 3 (k > n).", lo=0.0, hi=1e6),
    ParamSpec("smc.h_a", "double", 1.0, "Shape a of h in Theorem 3.", lo=0.0, hi=1e6),
    ParamSpec("smc.h_b", "double", 1.0, "Shape b of h in Theorem 3.", lo=0.0, hi=1e6),
    ParamSpec("smc.dbar", "double_array", _doc("zeros(n+1)")(lambda n: [0.0] * (n + 1)),
              "Bound |F| <= dbar = c0 + sum c_i |x_i|: [c0, c1..cn]."),
    ParamSpec("smc.l", "double_array", _binomial_l,
              "Post-tp surface l_1..l_(n-1) (Remark 6), Hurwitz-checked."),
    ParamSpec("smc.boundary_layer", "double", 0.0,
              "0: sign(s); > 0: sat(s / boundary_layer).", lo=0.0, hi=1e6),
    ParamSpec("smc.allow_low_gain", "bool", False, "Accept k <= n (outside Theorem 3)."),
    ParamSpec("linear.k", "double", 0.5,
              "k of u = -Kx with K the a,b -> 0 limit of Theorem 1 (n = 3: "
              "[k^3+2k, 3k^2+2, 3k]).", lo=0.0, hi=1e6),
    ParamSpec("linear.gains", "double_array", [0.0],
              "Explicit K (length n); [0.0] = derive K from linear.k."),
    ParamSpec("song2017.k", "double", 1.0, "Gain k of the Song et al. 2017 law.", lo=0.0, hi=1e6),
    ParamSpec("song2017.gains", "double_array", _doc("[0.6]*(n-1)")(lambda n: [0.6] * (n - 1)),
              "k_1..k_(n-1) of the Song et al. 2017 law (Example 1: 0.6, 0.6)."),
    ParamSpec("song2017.reading", "string", "corrected",
              "Factor v^-m (corrected, default) or v^m (as printed) in the Song law.",
              choices=("corrected", "printed")),
]

NODE_SPECS: dict[str, list[ParamSpec]] = {"plant": PLANT, "observer": OBSERVER,
                                          "controller": CONTROLLER}
NODES = tuple(NODE_SPECS)

#: Parameters rclpy declares by itself; allowed in files, ignored by pt_core.
ROS_OWN = frozenset({"use_sim_time", "start_type_description_service"})


def is_ros_own(name: str) -> bool:
    """Whether ``name`` is a parameter of rclpy itself (:data:`ROS_OWN`, ``qos_overrides.*``),
    not of a pt_control node: allowed in a parameter file, never a pt_core value."""
    return name in ROS_OWN or name.startswith("qos_overrides.")


def flatten(d: Mapping, prefix: str = "") -> dict[str, Any]:
    """Flatten nested maps to dotted names, as rcl's YAML parser does."""
    out: dict[str, Any] = {}
    for key, val in d.items():
        name = f"{prefix}{key}"
        if isinstance(val, Mapping):
            out.update(flatten(val, name + "."))
        else:
            out[name] = val
    return out


def _node_key(key: str) -> str:
    return key.strip("/").split("/")[-1] if key != "/**" else "/**"


def parse_params(doc: Mapping) -> dict[str, dict[str, Any]]:
    """Split a parsed parameter file into ``{node: {name: value}}``.

    The ``/**`` section is merged under each node's own section; node keys may
    carry a namespace (``/robot/controller``).
    """
    if not isinstance(doc, Mapping):
        raise ValueError("parameter file: top level must be a map of node names")
    sections: dict[str, dict[str, Any]] = {}
    for key, body in doc.items():
        if not isinstance(body, Mapping) or "ros__parameters" not in body:
            raise ValueError(f"parameter file: section {key!r} has no 'ros__parameters' map")
        params = body["ros__parameters"]
        if not isinstance(params, Mapping):
            raise ValueError(f"parameter file: {key}.ros__parameters must be a map")
        sections.setdefault(_node_key(str(key)), {}).update(flatten(params))
    for params in sections.values():  # parameters rclpy itself declares
        for name in [k for k in params if is_ros_own(k)]:
            del params[name]
    common = sections.pop("/**", {})
    return {node: {**common, **sections.get(node, {})} for node in NODES}


def load_params_file(path: str) -> dict[str, dict[str, Any]]:
    """Read a ROS 2 parameter YAML file into ``{node: {name: value}}``."""
    with open(path, encoding="utf-8") as fh:
        try:
            doc = yaml.safe_load(fh)
        except yaml.YAMLError as exc:
            raise ValueError(f"parameter file {path}: invalid YAML: {exc}") from None
    return parse_params(doc or {})


def _check_type(node: str, spec: ParamSpec, value: Any) -> Any:
    where = f"{node}.{spec.name}"
    k = spec.kind
    if k == "bool":
        ok = isinstance(value, bool)
    elif k == "int":
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif k == "double":
        ok = isinstance(value, float)
    elif k == "string":
        ok = isinstance(value, str)
    else:  # double_array
        ok = isinstance(value, (list, tuple)) and all(isinstance(v, float) for v in value)
    if not ok:
        hint = " (write doubles with a decimal point, e.g. 6.0)" if k in ("double",
                                                                      "double_array") else ""
        raise ValueError(f"{where}: expected {k}, got {value!r}{hint}")
    if spec.choices and value not in spec.choices:
        raise ValueError(f"{where}: must be one of {list(spec.choices)}, got {value!r}")
    if k in ("int", "double") and ((spec.lo is not None and value < spec.lo)
                                   or (spec.hi is not None and value > spec.hi)):
        raise ValueError(f"{where}: must lie in [{spec.lo}, {spec.hi}], got {value!r}")
    return list(value) if k == "double_array" else value


def resolve_params(node: str, overrides: Mapping[str, Any],
                   ignore_unknown: bool = False) -> dict[str, Any]:
    """All parameters of ``node``: defaults (for its order) updated by ``overrides``.

    Raises
    ------
    ValueError
        For an unknown name (unless ``ignore_unknown``), a wrong type or an
        out-of-range value, naming ``node.parameter``.
    """
    specs = {s.name: s for s in NODE_SPECS[node]}
    unknown = sorted(set(overrides) - set(specs))
    if unknown and not ignore_unknown:
        raise ValueError(f"{node}: unknown parameter(s) {unknown}")
    n = overrides.get("order", specs["order"].default)
    n = _check_type(node, specs["order"], n)
    out: dict[str, Any] = {}
    for name, spec in specs.items():
        out[name] = _check_type(node, spec, overrides[name]) if name in overrides \
            else spec.default_for(n)
    return out


def spec_of(node: str, name: str) -> ParamSpec:
    """The :class:`ParamSpec` of ``node``'s parameter ``name``."""
    for s in NODE_SPECS[node]:
        if s.name == name:
            return s
    raise KeyError(f"{node}: no parameter {name!r}")



def markdown_tables() -> str:
    """The parameter reference of README.md, generated from the specs."""
    lines: list[str] = []
    shown_common = {s.name for s in COMMON}
    groups = [("Common to all nodes (`/**` section)", COMMON)] + [
        (f"`{node}`", [s for s in specs if s.name not in shown_common])
        for node, specs in NODE_SPECS.items()]
    for title, specs in groups:
        lines += [f"#### {title}", "", "| parameter | type | default | range / choices | ro | "
                  "description |", "|---|---|---|---|---|---|"]
        for s in specs:
            default = s.default.doc if callable(s.default) else repr(s.default)
            if s.choices:
                rng = " \\| ".join(s.choices)
            elif s.lo is not None:
                rng = f"[{s.lo}, {s.hi}]" if s.kind == "int" else f"[{s.lo:g}, {s.hi:g}]"
            else:
                rng = ""
            desc = s.description.replace("|", "\\|")
            lines.append(f"| `{s.name}` | {s.kind} | {default} | {rng} | "
                         f"{'yes' if s.read_only else ''} | {desc} |")
        lines.append("")
    return "\n".join(lines)


if __name__ == "__main__":
    print(markdown_tables())
