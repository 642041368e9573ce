"""plant_node starts with the defaults of pt_core's specs and offers its interface (in-process)."""

from pt_plant_sim.plant_node import PlantNode
from pt_ros_common.testing import check_node_interface


def test_node_interface():
    check_node_interface(PlantNode, "plant", ("-p", "autostart:=false"))


def _topics(node, direction):
    of = (node.get_publisher_names_and_types_by_node if direction == "pub"
          else node.get_subscriber_names_and_types_by_node)
    return {name for name, _ in of("plant", "/")}


def test_each_interface_offers_its_own_topics():
    """``interface: state``: the loop's topics; ``interface: joint``: a ros2_control joint's,
    and none of the loop's (both objects have the plant's protocol).
    """
    import time

    import rclpy
    from rclpy.lifecycle import TransitionCallbackReturn

    from pt_plant_sim.canonical_mode import CanonicalInterface, PlantInterface
    from pt_plant_sim.joint_mode import JointInterface
    from pt_ros_common.domain import reserve_domain

    cases = [((), CanonicalInterface, {"/state", "/output", "/clock", "/plant/status"},
              {"/control"}),
             (("-p", "interface:=joint", "-p", "lockstep:=false", "-p", "order:=2"),
              JointInterface, {"/joint_states", "/plant/status"},
              {"/effort_controller/commands"})]
    for args, interface_class, pubs, subs in cases:
        with reserve_domain() as res:
            rclpy.init(args=["plant", "--ros-args", "-p", "autostart:=false", *args],
                       domain_id=res.domain)
            try:
                node = PlantNode()
                try:
                    assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
                    assert isinstance(node.io, interface_class)
                    for member in ("reset", "publish_sample", "ready", "held_control",
                                   "caught_up_control", "diagnostics"):
                        assert callable(getattr(node.io, member)), member
                        assert hasattr(PlantInterface, member)
                    end = time.monotonic() + 10.0   # the graph shows new endpoints soon
                    while True:
                        got_pubs, got_subs = _topics(node, "pub"), _topics(node, "sub")
                        if (pubs <= got_pubs and subs <= got_subs) or time.monotonic() > end:
                            break
                        time.sleep(0.05)
                    assert pubs <= got_pubs and subs <= got_subs, (got_pubs, got_subs)
                    other = {"/state", "/output", "/clock", "/joint_states"} - pubs
                    assert not other & got_pubs, got_pubs
                    assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
                finally:
                    node.destroy_node()
            finally:
                rclpy.shutdown()
