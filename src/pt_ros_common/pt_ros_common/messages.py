"""The wire convention of every pt_control data topic.

Each data topic is a ``std_msgs/msg/Float64MultiArray`` with

* ``data[0]`` = the sample time ``t = k / rate_hz`` in seconds since the
  episode start (simulated time, independent of the publisher's ROS clock;
  the plant also publishes it on ``/clock``);
* ``data[1:]`` = the values of that sample;
* ``layout.dim`` = one ``MultiArrayDimension`` whose ``label`` names the
  fields comma-separated (``"t,x1,x2,x3"``), ``size`` = ``stride`` =
  ``len(data)``; ``layout.data_offset`` = 0.

A consumer can therefore tell exactly when a sample was taken and which
field is which without knowing the publisher's parameters.
"""

from __future__ import annotations

import math
from array import array
from typing import Sequence

import numpy as np
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout

from pt_core.simulate import unique_samples

__all__ = ["field_labels", "make_array", "parse_array", "samples_by_time", "MalformedMessage",
           "ArrayPublisher"]


class MalformedMessage(ValueError):
    """A received array breaks the wire convention; ``cause`` names the rule."""

    def __init__(self, cause: str, detail: str) -> None:
        super().__init__(f"{cause}: {detail}")
        self.cause = cause


def field_labels(prefix: str, n: int) -> list[str]:
    """Return ``["t", prefix1, ..., prefixn]`` (``n = 0`` gives ``["t", prefix]``)."""
    if n == 0:
        return ["t", prefix]
    return ["t"] + [f"{prefix}{i}" for i in range(1, n + 1)]


def make_array(t: float, values: Sequence[float], labels: Sequence[str]) -> Float64MultiArray:
    """Build a message of the convention from a sample time and its values."""
    data = [float(t)] + [float(v) for v in values]
    if len(labels) != len(data):
        raise ValueError(f"labels {list(labels)} do not match {len(data)} data fields")
    dim = MultiArrayDimension(label=",".join(labels), size=len(data), stride=len(data))
    return Float64MultiArray(layout=MultiArrayLayout(dim=[dim], data_offset=0), data=data)


def samples_by_time(msgs, strict: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """Received Float64MultiArray messages of the wire convention (``data[0]`` the sample
    time) as ``(t, values)``, one sample per time in time order, the first copy of each
    (:func:`pt_core.simulate.unique_samples`; ``strict`` refuses a time repeated with other
    values).  ``values`` has shape (N, fields - 1).
    """
    msgs = list(msgs)
    return unique_samples([m.data[0] for m in msgs], [m.data[1:] for m in msgs], strict)


class ArrayPublisher:
    """Publisher of one topic of the convention, with fixed labels (the nodes' outputs).

    Builds the layout once, and skips building and publishing a sample while
    no subscription is matched (a volatile topic delivers it to nobody), which
    keeps unwatched outputs off the loop's time budget (docs/BENCHMARKS.md).

    Parameters
    ----------
    node : rclpy.node.Node
    topic : str
    labels : sequence of str
        ``["t", ...]``: the first field is the sample time.
    qos : rclpy.qos.QoSProfile
    lifecycle : bool
        Use a lifecycle publisher of ``node`` (a ``LifecycleNode``): it publishes only while
        the node is active.
    """

    def __init__(self, node, topic: str, labels: Sequence[str], qos,
                 lifecycle: bool = False) -> None:
        self.labels = list(labels)
        create = node.create_lifecycle_publisher if lifecycle else node.create_publisher
        self.publisher = create(Float64MultiArray, topic, qos)
        self._layout = make_array(0.0, [0.0] * (len(self.labels) - 1), self.labels).layout

    def has_subscribers(self) -> bool:
        """Whether a subscription is matched (worth computing a costly value for)."""
        return self.publisher.get_subscription_count() > 0

    def publish(self, t: float, values: Sequence[float]) -> bool:
        """Publish sample ``(t, values)``; False when nobody listens (nothing built)."""
        if len(values) + 1 != len(self.labels):
            raise ValueError(f"labels {self.labels} do not match {len(values) + 1} data fields")
        if not self.publisher.get_subscription_count():
            return False
        msg = Float64MultiArray()
        msg.layout = self._layout
        msg.data = array("d", [t, *values])
        self.publisher.publish(msg)
        return True


def parse_array(msg: Float64MultiArray, labels: Sequence[str]) -> tuple[float, list[float]]:
    """Check a received message against the convention and return ``(t, values)``.

    Raises
    ------
    MalformedMessage
        With ``cause`` one of ``"labels"``, ``"length"``, ``"non_finite"``.
    """
    dims = msg.layout.dim
    expected = ",".join(labels)
    if len(dims) != 1 or dims[0].label != expected:
        got = [d.label for d in dims]
        raise MalformedMessage("labels", f"expected layout label {expected!r}, got {got}")
    data = list(msg.data)
    if len(data) != len(labels):
        raise MalformedMessage("length", f"expected {len(labels)} values, got {len(data)}")
    if not all(math.isfinite(v) for v in data):
        raise MalformedMessage("non_finite", f"NaN or Inf in {data}")
    return data[0], data[1:]
