"""The wire convention: round trip and every malformation cause."""

import math

import pytest
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from pt_ros_common.messages import MalformedMessage, field_labels, make_array, parse_array


def test_round_trip_and_layout():
    labels = field_labels("x", 3)
    assert labels == ["t", "x1", "x2", "x3"]
    msg = make_array(0.25, [1.0, -2.0, 3.5], labels)
    dim = msg.layout.dim[0]
    assert dim.label == "t,x1,x2,x3" and dim.size == 4 and dim.stride == 4
    assert parse_array(msg, labels) == (0.25, [1.0, -2.0, 3.5])


@pytest.mark.parametrize("mutate,cause", [
    (lambda m: setattr(m, "data", [0.0, 1.0, 2.0]), "length"),
    (lambda m: setattr(m, "data", [0.0, 1.0, math.nan, 2.0]), "non_finite"),
    (lambda m: setattr(m, "data", [0.0, 1.0, math.inf, 2.0]), "non_finite"),
    (lambda m: setattr(m.layout, "dim", []), "labels"),
    (lambda m: setattr(m.layout, "dim", [MultiArrayDimension(label="t,a,b,c", size=4,
                                                             stride=4)]), "labels"),
])
def test_malformed_messages_name_their_cause(mutate, cause):
    labels = field_labels("x", 3)
    msg = make_array(0.0, [1.0, 2.0, 3.0], labels)
    mutate(msg)
    with pytest.raises(MalformedMessage) as exc:
        parse_array(msg, labels)
    assert exc.value.cause == cause


def test_make_array_rejects_label_mismatch():
    with pytest.raises(ValueError):
        make_array(0.0, [1.0], ["t", "x1", "x2"])
    assert isinstance(make_array(0.0, [], ["t"]), Float64MultiArray)
