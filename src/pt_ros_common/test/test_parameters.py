"""NodeParameters declares every pt_core spec with its descriptor (in-process node)."""


import pytest
import rclpy
from rcl_interfaces.msg import ParameterType
from rclpy.node import Node

from pt_core.config import build_controller, build_plant
from pt_core.params import NODE_SPECS
from pt_ros_common.domain import reserve_domain
from pt_ros_common.parameters import BadParameterFile, NodeParameters, descriptor_of

@pytest.fixture
def ctx():
    """A context on a reserved domain (in-process nodes still join DDS)."""
    with reserve_domain() as res:
        c = rclpy.Context()
        rclpy.init(context=c, domain_id=res.domain)
        yield c
        rclpy.try_shutdown(context=c)


@pytest.mark.parametrize("kind,builder", [("controller", build_controller),
                                          ("plant", build_plant)])
def test_every_spec_declared_with_its_descriptor(ctx, kind, builder):
    node = Node(kind, context=ctx, start_parameter_services=False)
    try:
        params = NodeParameters(node, kind, builder, lambda v, b: None)
        for spec in NODE_SPECS[kind]:
            d = node.describe_parameter(spec.name)
            assert d.description and d.read_only == spec.read_only
            assert d.type == descriptor_of(spec).type
            assert params.values[spec.name] == node.get_parameter(spec.name).value or \
                spec.kind == "double_array"
        assert node.describe_parameter("order").type == ParameterType.PARAMETER_INTEGER
    finally:
        node.destroy_node()


def test_invalid_override_raises_bad_parameter_file(ctx):
    node = Node("controller", context=ctx, start_parameter_services=False,
                parameter_overrides=[rclpy.parameter.Parameter("ntv.h_b", value=3.0)])
    try:
        with pytest.raises(BadParameterFile, match="ntv.h_b"):
            NodeParameters(node, "controller", build_controller, lambda v, b: None)
    finally:
        node.destroy_node()
