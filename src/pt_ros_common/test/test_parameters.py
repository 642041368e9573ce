"""NodeParameters: every spec declared with its descriptor, bad start-up values recorded
(never fatal at declaration), on-set validates only, post-set applies (in-process nodes).
"""

import pytest
from rcl_interfaces.msg import ParameterType
from rclpy.node import Node
from rclpy.parameter import Parameter

from pt_core.config import build_controller, build_plant
from pt_core.nodes import node_specs
from pt_ros_common.deployment import SPECS as DEPLOYMENT
from pt_ros_common.testing import ros_context
from pt_ros_common.parameters import NODE_OPTIONS, BadParameterFile, NodeParameters, descriptor_of


@pytest.fixture
def ctx():
    """A context on a reserved domain (in-process nodes still join DDS)."""
    with ros_context() as c:
        yield c


def _node(ctx, role, **overrides):
    return Node(role, context=ctx, start_parameter_services=False,
                parameter_overrides=[Parameter(k, value=v) for k, v in overrides.items()],
                **NODE_OPTIONS)


@pytest.mark.parametrize("role,builder", [("controller", build_controller),
                                          ("plant", build_plant)])
def test_every_spec_declared_with_its_descriptor(ctx, role, builder):
    node = _node(ctx, role)
    try:
        params = NodeParameters(node, role, builder, lambda v, b: None)
        params.configure()
        for spec in node_specs(role) + DEPLOYMENT:
            d = node.describe_parameter(spec.name)
            assert d.description and d.read_only == spec.read_only
            assert d.type == descriptor_of(spec).type
            if spec not in DEPLOYMENT:
                assert params.values[spec.name] == spec.default_for(3)
        assert node.describe_parameter("order").type == ParameterType.PARAMETER_INTEGER
        # only the selected law's parameters exist
        names = set(node.list_parameters([], 0).names)
        if role == "controller":
            assert "ntv.k" in names and not any(n.startswith(("smc.", "linear.", "song2017."))
                                                for n in names)
    finally:
        node.destroy_node()


def test_an_open_bound_is_a_constraint_not_a_range():
    """ntv.k > 0: an inclusive ROS range [0, 1e6] would claim 0 is allowed."""
    from pt_core.ntv import K, R
    d = descriptor_of(K)
    assert not d.floating_point_range and d.additional_constraints == "must be > 0 and <= 1e+06"
    d = descriptor_of(R)
    assert d.integer_range[0].from_value == 0 and d.integer_range[0].to_value == 1


def test_bad_startup_values_are_recorded_and_fail_configure(ctx):
    node = _node(ctx, "controller", **{"ntv.h_b": 3.0, "ntv.k": 6, "ntv.kk": 1.0})
    try:
        params = NodeParameters(node, "controller", build_controller, lambda v, b: None)
        # declaration went through: defaults in place, node alive
        assert node.get_parameter("ntv.k").value == 6.0
        assert not node.has_parameter("ntv.kk")
        assert set(params.errors) == {"ntv.k", "(unknown)"}
        with pytest.raises(BadParameterFile) as err:
            params.configure()
        assert "controller.ntv.k: expected double, got 6" in str(err.value)
        assert "unknown parameter(s) ['ntv.kk']" in str(err.value)
        assert not params.configured
    finally:
        node.destroy_node()
    node = _node(ctx, "controller", **{"ntv.h_b": 3.0})
    try:
        params = NodeParameters(node, "controller", build_controller, lambda v, b: None)
        with pytest.raises(BadParameterFile, match=r"ntv\.h_b: must be <= ntv\.h_a"):
            params.configure()
    finally:
        node.destroy_node()


def test_on_set_validates_post_set_applies(ctx):
    node = _node(ctx, "controller")
    applied = []
    try:
        params = NodeParameters(node, "controller", build_controller,
                                lambda v, b: applied.append((v["ntv.k"], b.k)))
        law = params.configure()
        res = node.set_parameters([Parameter("ntv.k", value=2.0)])[0]
        assert not res.successful and "ntv.k: must be > order n = 3" in res.reason
        assert node.get_parameter("ntv.k").value == 6.0 and params.built is law and not applied
        res = node.set_parameters([Parameter("ntv.k", value=8.0)])[0]
        assert res.successful and applied == [(8.0, 8.0)] and params.built.k == 8.0
        res = node.set_parameters([Parameter("u_max", value=-1.0)])[0]
        # a closed range is the descriptor's: rclpy refuses it before pt_core is asked
        assert not res.successful and "u_max out of range Min: 0.0" in res.reason
        res = node.set_parameters([Parameter("ntv.k", value=0.0)])[0]   # open bound: pt_core
        assert not res.successful and "ntv.k: must be > 0 and <= 1e+06, got 0.0" in res.reason
    finally:
        node.destroy_node()


def test_a_refused_startup_value_can_be_set_right_before_configure(ctx):
    node = _node(ctx, "controller", **{"tp": -1.0})
    try:
        params = NodeParameters(node, "controller", build_controller, lambda v, b: None)
        assert "tp" in params.errors
        assert node.set_parameters([Parameter("tp", value=3.0)])[0].successful
        assert params.errors == {}
        assert params.configure().schedule.tp == 3.0
    finally:
        node.destroy_node()
