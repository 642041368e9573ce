"""ManagedNode transitions (in-process): an exception in a transition is reported, not lost."""

import rclpy
from rclpy.lifecycle import TransitionCallbackReturn

from pt_core.config import build_controller
from pt_ros_common.domain import reserve_domain
from pt_ros_common.lifecycle import ManagedNode


class _BrokenSetup(ManagedNode):
    def setup(self, built) -> None:
        raise RuntimeError("boom in setup")


def test_an_exception_in_a_transition_is_logged_and_the_node_stays_usable(capfd):
    """rclpy turns the exception into ERROR silently; the node logs it with its traceback,
    cleans up (on_error) and is *unconfigured* again, alive.
    """
    with reserve_domain() as res:
        rclpy.init(domain_id=res.domain)
        try:
            node = _BrokenSetup("controller", "controller", build_controller)
            assert node.trigger_configure() == TransitionCallbackReturn.ERROR
            err = capfd.readouterr().err
            assert "on_configure raised (the transition fails)" in err, err
            assert "RuntimeError: boom in setup" in err and "Traceback" in err, err
            assert node.state_label == "unconfigured" and not node.active
            node.destroy_node()
        finally:
            rclpy.try_shutdown()
