"""QoS profiles of the pt_control topics."""

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["DATA_QOS", "STATUS_QOS"]

#: Data topics (state, output, state_estimate, control): reliable, volatile, last 100 samples
#: (deep enough that a recorder never loses a sample at 1 kHz).
DATA_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)

#: ~/status and /diagnostics.
STATUS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
