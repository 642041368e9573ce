"""The deep-history profile works: a reader that does not take its samples while its writer
sends 8000 still gets every one (Fast DDS's defaults keep 5000 and lose the rest; measured
here with ``_received("default")``: 5000 of 8000, the first 5000).

Each case runs in a fresh Python process: Fast DDS reads its profiles file once, when the
process's first participant is made.
"""

from __future__ import annotations

import os
import subprocess
import sys

from pt_ros_common.dds_profile import ENV, PROFILE, use_deep_history
from pt_ros_common.domain import reserve_domain

SAMPLES = 8000

SCRIPT = f"""
import sys, time
from pt_ros_common.dds_profile import use_deep_history
if sys.argv[1] == "deep":
    use_deep_history()
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import Float64MultiArray
from pt_ros_common.qos import DATA_QOS
domain = int(sys.argv[2])
writer_ctx, reader_ctx = rclpy.Context(), rclpy.Context()
rclpy.init(context=writer_ctx, domain_id=domain)
rclpy.init(context=reader_ctx, domain_id=domain)
writer = rclpy.create_node("writer", context=writer_ctx)
reader = rclpy.create_node("reader", context=reader_ctx)
pub = writer.create_publisher(Float64MultiArray, "backlog", DATA_QOS)
got = []
reader.create_subscription(Float64MultiArray, "backlog", lambda m: got.append(m.data[0]),
                           QoSProfile(history=HistoryPolicy.KEEP_ALL, depth=1,
                                      reliability=ReliabilityPolicy.RELIABLE))
end = time.monotonic() + 30.0
while pub.get_subscription_count() == 0 and time.monotonic() < end:
    time.sleep(0.01)
time.sleep(0.5)
for k in range({SAMPLES}):   # nothing is taken meanwhile: the reader holds the backlog
    pub.publish(Float64MultiArray(data=[float(k)]))
executor = SingleThreadedExecutor(context=reader_ctx)
executor.add_node(reader)
idle_until = time.monotonic() + 1.0
while time.monotonic() < idle_until:
    n = len(got)
    executor.spin_once(timeout_sec=0.05)
    if len(got) != n:
        idle_until = time.monotonic() + 1.0
print(len(got), got == [float(k) for k in range(len(got))])
"""


def _received(mode: str) -> tuple[int, bool]:
    env = {k: v for k, v in os.environ.items() if k != ENV}
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    with reserve_domain() as res:
        out = subprocess.run([sys.executable, "-c", SCRIPT, mode, str(res.domain)], env=env,
                             capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-3000:]
    count, in_order = out.stdout.split()
    return int(count), in_order == "True"


def test_a_reader_with_the_deep_profile_holds_a_backlog_of_8000() -> None:
    assert PROFILE.is_file()
    assert _received("deep") == (SAMPLES, True)


def test_a_profiles_file_of_the_user_is_kept() -> None:
    env = {ENV: "/etc/my_profiles.xml"}
    assert not use_deep_history(env) and env[ENV] == "/etc/my_profiles.xml"
    env = {}
    assert use_deep_history(env) and env[ENV] == str(PROFILE)
