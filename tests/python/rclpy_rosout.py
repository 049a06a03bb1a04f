#!/usr/bin/env python3
"""ROS 2's own rclpy (rmw_fastrtps_cpp) reading /rosout as rqt_console does.

  rclpy_rosout.py --name LOGGER --contains TEXT [--seconds S]

Subscribes with rcl's rosout QoS (reliable, transient local, keep last 1000), waits up to S
seconds (10) for a line of logger LOGGER containing TEXT, and prints one JSON object: that line
(or null) and how many lines each logger sent. ROS_DOMAIN_ID chooses the domain. Run it only
inside scripts/netns-run.
"""
import argparse
import json
import sys
import time

import rclpy
from rcl_interfaces.msg import Log
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--name", required=True)
    ap.add_argument("--contains", required=True)
    ap.add_argument("--seconds", type=float, default=10.0)
    a = ap.parse_args()
    rclpy.init()
    node = rclpy.create_node("agree_rclpy_rosout_peer")
    counts, found = {}, []

    def on_log(m):
        counts[m.name] = counts.get(m.name, 0) + 1
        if not found and m.name == a.name and a.contains in m.msg:
            found.append({"name": m.name, "level": m.level, "msg": m.msg, "file": m.file,
                          "function": m.function, "line": m.line,
                          "stamp": m.stamp.sec + m.stamp.nanosec * 1e-9})

    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(Log, "/rosout", on_log, qos)
    deadline = time.monotonic() + a.seconds
    while not found and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.1)
    print(json.dumps({"found": found[0] if found else None, "counts": counts,
                      "rmw": rclpy.get_rmw_implementation_identifier()}))
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
