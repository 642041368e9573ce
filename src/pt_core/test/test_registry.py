"""The law registry, and every parameter rule enforced by the class it configures.

The ROS descriptors and the file checks come from the same :class:`ParamSpec` objects the
classes call, so the range a user is shown cannot drift from what the class accepts; these
tests check that each class really applies its specs (a value just outside the rule,
handed to the class directly, without the file check in front, is refused naming the
parameter).
"""

from __future__ import annotations

import math
import random
import re

import pytest

from pt_core import observer, plant
from pt_core.config import build_controller, build_observer, build_plant
from pt_core.control import LawSpec
from pt_core.nodes import law_parameter, node_specs, resolve_params
from pt_core.params import ParamSpec
from pt_core.registry import LAWS, law, law_names
from pt_core.schedule import PhaseSchedule


def _outside(spec: ParamSpec) -> list:
    """Values that break ``spec``'s rule but have the right type."""
    if spec.value_type == "int":
        out = []
        if spec.lo is not None:
            out.append(int(spec.lo) - 1)
        if spec.hi is not None:
            out.append(int(spec.hi) + 1)
        return out
    if spec.value_type == "double":
        out = [math.nan, math.inf]
        if spec.lo is not None:
            out.append(spec.lo if spec.lo_open else spec.lo - max(1.0, abs(spec.lo)))
        if spec.hi is not None:
            out.append(spec.hi if spec.hi_open else spec.hi * 2.0)
        return out
    if spec.value_type == "string" and spec.choices:
        return ["no such choice"]
    if spec.value_type == "double_array":
        out = [[0.0, math.nan]]
        if spec.length is not None:
            out.append([0.0] * (spec.required_length(3) + 1))
        return out
    return []


def test_registry_lists_every_law_once_with_its_own_parameters():
    assert law_names() == tuple(LAWS) and law_parameter().choices == law_names()
    seen = set()
    for name, spec in LAWS.items():
        assert isinstance(spec, LawSpec) and spec.name == name and spec.summary
        assert f"{name} ({spec.summary})" in law_parameter().description
        prefix = {s.name.split(".")[0] for s in spec.params}
        assert prefix == {name}, f"{name}'s parameters must be named {name}.*"
        assert not (seen & {s.name for s in spec.params})
        seen |= {s.name for s in spec.params}
    with pytest.raises(ValueError, match=re.escape(f"law: must be one of {list(LAWS)}, "
                                                   f"got 'pid'")):
        law("pid")


@pytest.mark.parametrize("name", list(LAWS))
def test_each_law_builds_from_its_defaults(name):
    p = resolve_params("controller", {"law": name})
    ctrl = build_controller(p)
    assert ctrl.n == 3 and all(math.isfinite(v) for v in ctrl.compute(1.0, [0.1, 0.2, 0.3]))


@pytest.mark.parametrize("name", list(LAWS))
def test_each_law_is_what_its_spec_says(name, law_params, seed):
    """Over 20 of its examples: has_tp exactly when the law has a PhaseSchedule, tracks
    exactly when it has an error_law.
    """
    spec = LAWS[name]
    for i in range(20):
        n = max(spec.min_order, 1 + i % 5)
        p = law_params(name, n, random.Random(seed + i))
        ctrl = spec.build(p)
        assert ctrl.n == n
        assert spec.has_tp(p) == isinstance(ctrl.schedule, PhaseSchedule), p
        if spec.has_tp(p):
            assert (ctrl.schedule.tp, ctrl.schedule.switch_before,
                    ctrl.schedule.freeze_before) == (p["tp"], p["guard.switch_before"],
                                                     p["guard.freeze_before"])
        assert spec.tracks == callable(getattr(ctrl, "error_law", None))


def _controller_cases():
    for name, spec in LAWS.items():
        timed = spec.has_tp(resolve_params("controller", {"law": name}))
        common = ("u_max",) + (("tp", "guard.switch_before", "guard.freeze_before")
                               if timed else ())
        for s in spec.params + tuple(x for x in node_specs("controller", name)
                                     if x.name in common):
            for v in _outside(s):
                yield pytest.param(name, s.name, v, id=f"{name}-{s.name}={v!r}")


@pytest.mark.parametrize("law_name,param,value", list(_controller_cases()))
def test_the_law_class_refuses_what_its_spec_refuses(law_name, param, value):
    p = dict(resolve_params("controller", {"law": law_name}))
    p[param] = value
    with pytest.raises(ValueError, match=rf"{param.split('.')[-1]}\b"):
        LAWS[law_name].build(p)   # straight to the class: no file check in front


def _model_cases(module, builder, node):
    for s in module.PARAMS:
        for v in _outside(s):
            yield pytest.param(builder, node, s.name, v, id=f"{node}-{s.name}={v!r}")


@pytest.mark.parametrize("builder,node,param,value",
                         list(_model_cases(plant, build_plant, "plant"))
                         + list(_model_cases(observer, build_observer, "observer")))
def test_plant_and_observer_classes_refuse_what_their_specs_refuse(builder, node, param, value):
    if param.startswith("disturbance.") and param != "disturbance.type":
        extra = {"disturbance.type": "sinusoids"}
    else:
        extra = {}
    p = dict(resolve_params(node, extra))
    p[param] = value
    with pytest.raises(ValueError, match=rf"{param.split('.')[-1]}\b"):
        builder(p)
