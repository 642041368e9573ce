"""record_node's parameters (in-process): each declared once from its spec, with the rule in
its descriptor; a start-up value that breaks a rule, or an unknown name, fails ``configure``
with the rule, and the bag is not created.
"""

import pytest
from rclpy.lifecycle import TransitionCallbackReturn
from rclpy.parameter import Parameter

from pt_bag.record_node import SPECS, RecordNode
from pt_ros_common.testing import ros_context

SUCCESS, FAILURE = TransitionCallbackReturn.SUCCESS, TransitionCallbackReturn.FAILURE


@pytest.fixture
def ctx():
    """A context on a reserved domain (in-process nodes still join DDS)."""
    with ros_context() as c:
        yield c


def _recorder(ctx, out, **params) -> RecordNode:
    return RecordNode(["/a"], str(out), context=ctx,
                      parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


def test_every_parameter_has_its_spec_and_the_arguments_are_the_defaults(ctx, tmp_path):
    rec = _recorder(ctx, tmp_path / "bag", duration=2.5)
    try:
        names = set(rec.list_parameters([], 0).names) - {"use_sim_time",
                                                         "start_type_description_service"}
        assert names == {s.name for s in SPECS}
        assert rec.get_parameter("topics").value == ["/a"]             # the argument
        assert rec.get_parameter("out").value == str(tmp_path / "bag")
        assert rec.get_parameter("require_topics").value == []
        assert rec.duration == 2.5                                     # the override
        d = rec.describe_parameter("storage")
        assert "One of: mcap, sqlite3." in d.description
        assert rec.describe_parameter("managed").read_only
        assert rec.describe_parameter("duration").floating_point_range[0].to_value == 1e9
        assert rec.trigger_configure() == SUCCESS and rec.storage == "mcap"
        rec.trigger_shutdown()
    finally:
        rec.destroy_node()


@pytest.mark.parametrize("params, reason", [
    ({"duration": -1.0}, "record_node.duration: must lie in [0, 1e+09], got -1.0"),
    ({"duration": 5}, "record_node.duration: expected double, got 5"),
    ({"storage": "zip"}, "record_node.storage: must be one of ['mcap', 'sqlite3'], got 'zip'"),
    ({"topic": ["/a"]}, "unknown parameter(s) ['topic'] for record_node"),
])
def test_a_value_that_breaks_its_rule_fails_configure_with_the_rule(ctx, tmp_path, params,
                                                                   reason):
    rec = _recorder(ctx, tmp_path / "bag", **params)
    try:
        assert rec.trigger_configure() == FAILURE
        assert reason in rec.configure_error, rec.configure_error
        assert not (tmp_path / "bag").exists()
    finally:
        rec.destroy_node()


def test_a_change_is_checked_and_taken_at_the_next_configure(ctx, tmp_path):
    rec = _recorder(ctx, tmp_path / "bag")
    try:
        res = rec.set_parameters([Parameter("match_timeout", value=-2.0)])[0]
        # a closed range is the descriptor's: rclpy refuses it before the spec is asked
        assert not res.successful and "out of range Min: 0.0, Max: 3600.0" in res.reason
        res = rec.set_parameters([Parameter("storage", value="zip")])[0]
        assert not res.successful and "must be one of ['mcap', 'sqlite3']" in res.reason
        assert rec.set_parameters([Parameter("storage", value="sqlite3")])[0].successful
        assert rec.trigger_configure() == SUCCESS and rec.storage == "sqlite3"
        assert (tmp_path / "bag" / "bag.db3").exists()
        rec.trigger_shutdown()
    finally:
        rec.destroy_node()
