#!/usr/bin/env python3
"""Independent readers for the suite's bags (rosbags, mcap + mcap-ros2-support).

  check_bag.py verify BAG_DIR EXPECTED.json   read BAG_DIR with rosbags.rosbag2.Reader and its .mcap with
                                             mcap_ros2.reader.read_ros2_messages; every message must
                                             decode, JointStates must equal EXPECTED.json
  check_bag.py write BAG_DIR COUNT           write COUNT JointStates with rosbags' own Writer
  check_bag.py session BAG_DIR               read a therapy session bag with both readers: message counts
                                             per topic, and the session's facts from rosbags' messages

Prints one JSON line; exits non-zero on any mismatch.
"""
import json
import sys
from pathlib import Path

NAMES = ["shoulder_abduction", "shoulder_flexion", "shoulder_rotation", "elbow_flexion"]


def joint_state_dict(m):
    return {"sec": int(m.header.stamp.sec), "nanosec": int(m.header.stamp.nanosec),
            "frame_id": m.header.frame_id, "name": list(m.name),
            "position": [float(x) for x in m.position], "velocity": [float(x) for x in m.velocity],
            "effort": [float(x) for x in m.effort]}


def register_bag_types(reader, store):
    """The suite's own types, registered from the schemas stored in the bag."""
    from rosbags.typesys import get_types_from_msg

    types = {}
    for c in reader.connections:
        if c.msgtype not in store.types and c.msgdef is not None:
            types.update(get_types_from_msg(c.msgdef.data, c.msgtype))
    store.register(types)


def verify(bag: Path, expected_file: Path) -> int:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    from mcap_ros2.reader import read_ros2_messages

    expected = json.loads(expected_file.read_text())
    store = get_typestore(Stores.ROS2_JAZZY)
    counts, joint_states = {}, []
    with Reader(bag) as reader:
        register_bag_types(reader, store)
        for conn, _t, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.msgtype == "sensor_msgs/msg/JointState":
                joint_states.append(joint_state_dict(msg))
    mcap_counts, mcap_js = {}, []
    for f in sorted(bag.glob("*.mcap")):
        for m in read_ros2_messages(str(f)):
            mcap_counts[m.channel.topic] = mcap_counts.get(m.channel.topic, 0) + 1
            if m.schema.name == "sensor_msgs/msg/JointState":
                mcap_js.append(joint_state_dict(m.ros_msg))
    ok = (counts == expected["counts"] and mcap_counts == expected["counts"]
          and joint_states == expected["joint_states"] and mcap_js == expected["joint_states"])
    print(json.dumps({"ok": ok, "rosbags_counts": counts, "mcap_counts": mcap_counts,
                      "joint_states": len(joint_states)}))
    return 0 if ok else 1


def session(bag: Path) -> int:
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    from mcap_ros2.reader import read_ros2_messages

    store = get_typestore(Stores.ROS2_JAZZY)
    counts, facts = {}, {"demonstrations": [], "learned_stamps": [], "levels": [],
                         "commands": 0, "commands_outside": 0, "outcomes": []}
    profile = None
    ns = lambda st: int(st.sec) * 10**9 + int(st.nanosec)
    with Reader(bag) as reader:
        register_bag_types(reader, store)
        for conn, _t, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/agree/demonstrations":
                facts["demonstrations"].append(
                    [ns(d.header.stamp) + int(round(float(d.sample_time[-1]) * 1e9))
                     for d in msg.demonstrations])
            elif conn.topic == "/agree/learned_trajectory":
                facts["learned_stamps"].append(ns(msg.header.stamp))
            elif conn.topic == "/agree/exercise_target":
                facts["levels"].append(int(msg.level))
            elif conn.topic == "/agree/exercise_outcome":
                facts["outcomes"].append([msg.exercise, int(msg.target_id), int(msg.result)])
            elif conn.topic == "/agree/patient_profile":
                profile = msg
            elif conn.topic == "/agree/impedance_command":
                facts["commands"] += 1
                inside = profile is not None
                names = list(profile.joint_names) if profile is not None else []
                for name, q in zip(msg.joint_names, msg.position):
                    if not inside or name not in names:
                        inside = False
                        break
                    k = names.index(name)
                    inside = profile.min_position[k] <= q <= profile.max_position[k]
                if not inside:
                    facts["commands_outside"] += 1
    mcap_counts = {}
    for f in sorted(bag.glob("*.mcap")):
        for m in read_ros2_messages(str(f)):
            mcap_counts[m.channel.topic] = mcap_counts.get(m.channel.topic, 0) + 1
    ok = counts == mcap_counts
    print(json.dumps({"ok": ok, "rosbags_counts": counts, "mcap_counts": mcap_counts, "facts": facts}))
    return 0 if ok else 1


def write(bag: Path, count: int) -> int:
    from rosbags.rosbag2 import Writer, StoragePlugin
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_JAZZY)
    JointState = store.types["sensor_msgs/msg/JointState"]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    import numpy as np
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection("/joint_states", JointState.__msgtype__, typestore=store)
        t0 = 1_700_000_000_000_000_000
        for i in range(count):
            t = t0 + i * 10_000_000
            msg = JointState(header=Header(stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id="rosbags"),
                             name=NAMES, position=np.array([i * 0.001, -i * 0.001, 0.25, 1.0]),
                             velocity=np.array([0.0] * 4), effort=np.array([], dtype=np.float64))
            w.write(conn, t, store.serialize_cdr(msg, JointState.__msgtype__))
    print(json.dumps({"written": count}))
    return 0


if __name__ == "__main__":
    mode = sys.argv[1]
    if mode == "verify":
        sys.exit(verify(Path(sys.argv[2]), Path(sys.argv[3])))
    if mode == "session":
        sys.exit(session(Path(sys.argv[2])))
    if mode == "write":
        sys.exit(write(Path(sys.argv[2]), int(sys.argv[3])))
    sys.exit(f"unknown mode {mode}")
