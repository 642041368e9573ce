"""QoS profiles of the pt_control topics."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["DATA_QOS", "STATUS_QOS", "COMMAND_QOS", "data_qos", "input_qos"]

#: Data topics (state, output, state_estimate, control): reliable, volatile, last 10000 samples.
#: A reliable writer drops a sample a slow reader has not acknowledged only when its history
#: is full, so the depth is how long a reader (a recorder, a test probe) may stall without a
#: gap: 10 s at 1 kHz, about 1 MB per writer; a dead reader never blocks the loop (keep-last).
#: Fast DDS caps every endpoint at 5000 samples unless the process loads
#: :mod:`pt_ros_common.dds_profile` (the nodes, the recorder and the test probes do).
DATA_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10000,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

#: ~/status and /diagnostics: as deep as the data topics, since a node's ~/status has a
#: sample per loop sample (the plant's is its record of the control it applied) and a
#: reader that stalls for more than 1000 of them (1 s at 1 kHz; a test probe under load
#: did) would otherwise lose some.
STATUS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DATA_QOS.depth,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)

#: ros2_control commands (``<controller>/commands``) and ``joint_states``: what
#: forward_command_controller and joint_state_broadcaster use (rclcpp's SystemDefaultsQoS,
#: which Fast DDS makes reliable, volatile, keep last 10): the newest command is what counts.
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)


def data_qos(reliability: str) -> QoSProfile:
    """:data:`DATA_QOS` with the reliability of the ``qos.reliability`` parameter."""
    rel = (ReliabilityPolicy.BEST_EFFORT if reliability == "best_effort"
           else ReliabilityPolicy.RELIABLE)
    return QoSProfile(history=DATA_QOS.history, depth=DATA_QOS.depth, reliability=rel,
                      durability=DATA_QOS.durability)


def input_qos(reliability: str, lockstep: bool) -> QoSProfile:
    """QoS of a loop input's subscription: :func:`data_qos` in lockstep (every sample is
    answered); in real time a depth of 1, the newest sample only, so that a node that fell
    behind answers the present and not a backlog of old samples (matched with the same
    publishers: depth is not part of QoS compatibility).
    """
    qos = data_qos(reliability)
    if not lockstep:
        qos.depth = 1
    return qos
