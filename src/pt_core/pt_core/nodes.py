"""Which parameters each node of the loop has, and the nodes' loop settings.

The plant, observer and controller each have the common parameters
(:data:`pt_core.params.COMMON`), the parameters of what they compute (the plant's in
:mod:`pt_core.plant`, the observer's in :mod:`pt_core.observer`, the selected law's in
:mod:`pt_core.registry`) and the loop settings below (timeouts, what to do with a stale
input, when to start).  :func:`node_specs` lists them for one node, :func:`resolve_params`
turns a node's values into its complete, checked parameter dict: the dict every
``pt_core.config.build_*`` takes, for ``pt-sim`` and for the ROS nodes alike.
"""

from __future__ import annotations

from typing import Any, Mapping, Optional

from . import joint as _joint
from . import observer as _observer
from . import plant as _plant
from . import reference as _reference
from . import robot as _robot
from . import predict as _predict
from .control import U_MAX
from .params import COMMON, ORDER, ParamSpec
from .registry import LAWS, law
from .schedule import GUARD_FREEZE, GUARD_SWITCH, TP

__all__ = ["NODES", "node_specs", "resolve_params", "law_parameter", "FEEDBACK"]

NODES = ("plant", "observer", "controller")
STALE_ACTIONS = ("zero", "hold")

# -- plant loop ----------------------------------------------------------------------------
DURATION = ParamSpec("duration", "double", 10.0,
                     "Episode length (s); the plant stops advancing after it (0 = run forever).",
                     lo=0.0, hi=1e9)
AUTOSTART = ParamSpec("autostart", "bool", True,
                      "Start the first episode as soon as a controller is connected; False: wait "
                      "for a call of ~/reset (lets recorders and tests connect first).",
                      read_only=True)
CONTROL_TIMEOUT = ParamSpec("control_timeout", "double", 0.1,
                            "Real time: apply stale_control when the last control is older than "
                            "this (wall-clock s; 0 = never).", lo=0.0, hi=3600.0)
STALE_CONTROL = ParamSpec("stale_control", "string", "zero",
                          "Control applied while control is stale: zero | hold (the last value).",
                          choices=STALE_ACTIONS)
LOCKSTEP_TIMEOUT = ParamSpec("lockstep_timeout", "double", 0.5,
                             "Lockstep: re-publish the current sample if no control came within "
                             "this many wall-clock seconds.", lo=0.001, hi=3600.0)
WAIT_FOR_NODE = ParamSpec("wait_for_node", "string", "",
                          "Fully qualified name of a node (e.g. /record_node) that must "
                          "subscribe the plant's topics, matched, before an episode starts "
                          "(\"\" = none); so a recorder gets every sample from t = 0.",
                          read_only=True)
PUBLISH_CLOCK = ParamSpec("publish_clock", "bool", True,
                          "Publish /clock (rosgraph_msgs/Clock) at every sample while a "
                          "subscriber is matched, for use_sim_time.", read_only=True)

# -- observer loop ----------------------------------------------------------------------------
OBSERVER_INPUT_TIMEOUT = ParamSpec(
    "input_timeout", "double", 0.1,
    "Real time: report the control as stale when older than this (wall-clock s; the model "
    "keeps integrating with the last control; 0 = never).", lo=0.0, hi=3600.0)

# -- controller ----------------------------------------------------------------------------
#: The default of the controller's ``law`` parameter.
DEFAULT_LAW = "ntv"


def law_parameter() -> ParamSpec:
    """The controller's ``law`` parameter: its choices and description are the laws of
    :data:`pt_core.registry.LAWS`, as the table is when called.
    """
    return ParamSpec("law", "string", DEFAULT_LAW,
                     "Control law: " + " | ".join(f"{name} ({spec.summary})"
                                                  for name, spec in LAWS.items()) + ".",
                     read_only=True, choices=tuple(LAWS))


FEEDBACK = ParamSpec("feedback", "string", "state",
                     "Input topic: state (full state) | state_estimate (Theorem 2, observer).",
                     read_only=True, choices=("state", "state_estimate"))
CONTROLLER_INPUT_TIMEOUT = ParamSpec(
    "input_timeout", "double", 0.1,
    "Real time: publish stale_action when the input is older than this (wall-clock s; "
    "0 = never).", lo=0.0, hi=3600.0)
STALE_ACTION = ParamSpec("stale_action", "string", "zero",
                         "Control published while the input is stale: zero | hold (the last "
                         "value).", choices=STALE_ACTIONS)

_OWN: dict[str, tuple[ParamSpec, ...]] = {
    "plant": _plant.PARAMS + (DURATION, AUTOSTART, CONTROL_TIMEOUT, STALE_CONTROL,
                              LOCKSTEP_TIMEOUT, WAIT_FOR_NODE, PUBLISH_CLOCK)
              + _joint.PLANT_PARAMS,
    "observer": _observer.PARAMS + (OBSERVER_INPUT_TIMEOUT,),
    "controller": (FEEDBACK, TP, U_MAX, CONTROLLER_INPUT_TIMEOUT, STALE_ACTION,
                   GUARD_SWITCH, GUARD_FREEZE) + _reference.PARAMS + _predict.PARAMS,
    # the ros2_control bridge (pt_ros2_control_bridge) and the MuJoCo robot (pt_mujoco_sim):
    # not nodes of pt-sim's loop
    _joint.BRIDGE: _robot.BRIDGE_PARAMS,
    _robot.SIM: _robot.SIM_PARAMS + (DURATION, AUTOSTART, LOCKSTEP_TIMEOUT, PUBLISH_CLOCK),
}


def node_specs(node: str, law_name: Optional[str] = None) -> tuple[ParamSpec, ...]:
    """Every parameter of ``node``: the common ones, its own, and for the controller the
    parameters of the law ``law_name`` (default: the ``law`` parameter's default).
    """
    if node not in _OWN:
        raise ValueError(f"node: must be one of {list(_OWN)}, got {node!r}")
    if node == "controller":
        return (COMMON + (law_parameter(),) + _OWN[node]
                + law(law_name or DEFAULT_LAW).params)
    return COMMON + _OWN[node]


def resolve_params(node: str, values: Mapping[str, Any], ignore_unknown: bool = False,
                   strict: bool = True) -> dict[str, Any]:
    """All parameters of ``node``: the defaults for its order, updated by ``values``.

    Parameters
    ----------
    node : {"plant", "observer", "controller", "ros2_control_bridge", "mujoco_sim"}
    values : mapping
        Parameter values (a node's section of a parameter file, or what a node holds).
    ignore_unknown : bool
        Drop names ``node`` does not have instead of raising.  Names claimed by a parameter
        layer (:func:`pt_core.paramfile.parameter_layers`: the ROS deployment settings,
        the middleware's own parameters) are checked by that layer and dropped either way.
    strict : bool
        Types exactly as declared (values from a file or a ROS parameter service).

    Raises
    ------
    ValueError
        For an unknown name, a wrong type, a value outside its rule, naming
        ``node.parameter``.
    """
    from .paramfile import split_layers

    values, _ = split_layers(node, values, strict)
    n = ORDER.check(values.get("order", ORDER.default), strict=strict, where=f"{node}.order")
    law_name = None
    if node == "controller":
        law_name = law_parameter().check(values.get("law", DEFAULT_LAW), strict=strict,
                                         where="controller.law")
        if n < law(law_name).min_order:
            raise ValueError(f"order: law {law_name!r} needs n >= {law(law_name).min_order}, "
                             f"got {n}")
    specs = node_specs(node, law_name)
    names = {s.name for s in specs}
    unknown = sorted(set(values) - names)
    if unknown and not ignore_unknown:
        other = [f"{nm} (a parameter of law {ln!r})" for nm in unknown for ln, ls in LAWS.items()
                 if ln != law_name and nm in {s.name for s in ls.params}]
        hint = f"; {', '.join(other)}" if other else ""
        raise ValueError(f"{node}: unknown parameter(s) {unknown}{hint}")
    return {s.name: (s.check(values[s.name], n, strict, f"{node}.{s.name}")
                     if s.name in values else s.default_for(n)) for s in specs}
