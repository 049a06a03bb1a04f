#!/usr/bin/env python3
"""An independent FollowJointTrajectory action client on Cyclone DDS, speaking rmw_cyclonedds's
wire protocol: an action is three services and two topics (rcl_action's names), and every
request and reply carries a 16-byte header (client id, sequence number) before its body.
Types are built from the suite's `.msg`/`.srv`/`.action` files (rosmsg.py).

  fjt_client.py --domain D --action /agree_impedance_player/follow_joint_trajectory
      --beyond-elbow-deg 110

Runs, against the player driving the simulator:
  1. a goal past the patient's range (the elbow to --beyond-elbow-deg): its result;
  2. a valid 3 s reach with path and goal tolerances, and a second goal sent while it plays:
     feedback, the second goal's acceptance, the result, where the arm ends;
  3. a 3 s reach cancelled 1.5 s into it: the cancel's response, the result, the device's mode
     and the arm's speed afterwards;
  4. a goal shaped as MoveIt sends it (the arm's posture at 0 s, the target at 2 s) and a
     one-point goal at 2 s: their results and how long each took.
Prints one JSON line. Run it only inside scripts/netns-run.
"""
import argparse
import json
import math
import os
import pathlib
import random
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl.types import int64, uint64
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from cyclone_peer import NAMES, cyclone_uri
from rosmsg import Types

MSGS = pathlib.Path(__file__).resolve().parents[2] / "msgs"
ACCEPTED, EXECUTING, CANCELING, SUCCEEDED, CANCELED, ABORTED = 1, 2, 3, 4, 5, 6


class Service:
    """A client of one service, rmw_cyclonedds's layout: header fields ahead of the body."""

    def __init__(self, dp, qos, name, request, response, guid):
        self.writer = DataWriter(dp, Topic(dp, f"rq{name}Request", request, qos=qos), qos=qos)
        self.reader = DataReader(dp, Topic(dp, f"rr{name}Reply", response, qos=qos), qos=qos)
        self.request, self.guid, self.seq = request, guid, 0

    def matched(self):
        return self.writer.get_matched_subscriptions() and self.reader.get_matched_publications()

    def send(self, **body):
        self.seq += 1
        self.writer.write(self.request(client_guid=self.guid, sequence_number=self.seq, **body))
        return self.seq

    def reply(self, seq, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for m in self.reader.take(N=100):
                if getattr(m, "client_guid", None) == self.guid and m.sequence_number == seq:
                    return m
            time.sleep(0.01)
        return None


class Client:
    def __init__(self, dp, action):
        t = Types([MSGS, MSGS / "interfaces"])
        qos = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(seconds=1)),
                  Policy.History.KeepLast(10),
                  Policy.DataRepresentation(use_cdrv0_representation=True))
        latched = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(seconds=1)),
                      Policy.Durability.TransientLocal, Policy.History.KeepLast(1),
                      Policy.DataRepresentation(use_cdrv0_representation=True))
        self.t = t
        head = {"client_guid": uint64, "sequence_number": int64}
        uuid = t.get("unique_identifier_msgs/UUID")
        goal, result, feedback = t.parts("control_msgs", "action", "FollowJointTrajectory")
        self.Goal = t.struct("control_msgs", "Goal", goal,
                             "control_msgs::action::dds_::FollowJointTrajectory_Goal_")
        Result = t.struct("control_msgs", "Result", result,
                          "control_msgs::action::dds_::FollowJointTrajectory_Result_")
        Feedback = t.struct("control_msgs", "Feedback", feedback,
                            "control_msgs::action::dds_::FollowJointTrajectory_Feedback_")
        base = "control_msgs::action::dds_::FollowJointTrajectory_"
        self.t.built["control_msgs/Goal"] = self.Goal
        self.t.built["control_msgs/Result"] = Result
        self.t.built["control_msgs/Feedback"] = Feedback
        self.t.built["unique_identifier_msgs/UUID"] = uuid
        send_rq = t.struct("control_msgs", "SendGoalRq",
                           "unique_identifier_msgs/UUID goal_id\ncontrol_msgs/Goal goal",
                           base + "SendGoal_Request_", head)
        send_rp = t.struct("control_msgs", "SendGoalRp", "bool accepted\nbuiltin_interfaces/Time stamp",
                           base + "SendGoal_Response_", head)
        result_rq = t.struct("control_msgs", "ResultRq", "unique_identifier_msgs/UUID goal_id",
                             base + "GetResult_Request_", head)
        result_rp = t.struct("control_msgs", "ResultRp", "int8 status\ncontrol_msgs/Result result",
                             base + "GetResult_Response_", head)
        cancel_req_text, cancel_resp_text = t.parts("action_msgs", "srv", "CancelGoal")
        cancel_rq = t.struct("action_msgs", "CancelRq", cancel_req_text,
                             "action_msgs::srv::dds_::CancelGoal_Request_", head)
        cancel_rp = t.struct("action_msgs", "CancelRp", cancel_resp_text,
                             "action_msgs::srv::dds_::CancelGoal_Response_", head)
        self.GoalInfo = t.get("action_msgs/GoalInfo")
        self.UUID, self.Time = uuid, t.get("builtin_interfaces/Time")
        fb_msg = t.struct("control_msgs", "FeedbackMessage",
                          "unique_identifier_msgs/UUID goal_id\ncontrol_msgs/Feedback feedback",
                          base + "FeedbackMessage_")
        guid = random.getrandbits(64)
        self.send_goal = Service(dp, qos, f"{action}/_action/send_goal", send_rq, send_rp, guid)
        self.get_result = Service(dp, qos, f"{action}/_action/get_result", result_rq, result_rp, guid)
        self.cancel = Service(dp, qos, f"{action}/_action/cancel_goal", cancel_rq, cancel_rp, guid)
        every = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(seconds=1)),
                    Policy.History.KeepAll,
                    Policy.DataRepresentation(use_cdrv0_representation=True))
        self.feedback = DataReader(dp, Topic(dp, f"rt{action}/_action/feedback", fb_msg, qos=qos),
                                   qos=every)
        js = t.get("sensor_msgs/JointState")
        sensor = Qos(Policy.Reliability.BestEffort, Policy.History.KeepLast(5),
                     Policy.DataRepresentation(use_cdrv0_representation=True))
        self.joints = DataReader(dp, Topic(dp, "rt/joint_states", js, qos=sensor), qos=sensor)
        exo = t.get("agree_msgs/ExoStatus")
        self.device = DataReader(dp, Topic(dp, "rt/agree/status", exo, qos=latched), qos=latched)

    def ready(self, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if all(s.matched() for s in (self.send_goal, self.get_result, self.cancel)) \
                    and self.feedback.get_matched_publications():
                return True
            time.sleep(0.05)
        return False

    def arm(self, timeout=2.0):
        """The latest (positions, velocities) in NAMES order."""
        deadline, last = time.monotonic() + timeout, None
        while time.monotonic() < deadline:
            for m in self.joints.take(N=100):
                if hasattr(m, "name"):
                    last = m
            if last is not None:
                idx = [list(last.name).index(n) for n in NAMES]
                return [last.position[i] for i in idx], [last.velocity[i] for i in idx]
            time.sleep(0.01)
        raise RuntimeError("no /joint_states")

    def goal(self, to_deg, seconds, path_tol=0.0, goal_tol=0.0, points=31, goal_time_s=1):
        """A goal as MoveIt sends one: the arm's posture at 0 s, then a minimum-jerk path to
        `to_deg` at `seconds` (`points` of them; 1 = the target alone, at `seconds`)."""
        q0, _ = self.arm()
        to = [math.radians(d) for d in to_deg]
        P = self.t.get("trajectory_msgs/JointTrajectoryPoint")
        D = self.t.get("builtin_interfaces/Duration")
        n = points - 1
        points = []
        for u in [1.0] if n == 0 else [k / n for k in range(n + 1)]:
            s = 10 * u**3 - 15 * u**4 + 6 * u**5
            ns = int(seconds * u * 1e9)
            points.append(P(positions=[a + (b - a) * s for a, b in zip(q0, to)], velocities=[],
                            accelerations=[], effort=[],
                            time_from_start=D(sec=ns // 10**9, nanosec=ns % 10**9)))
        Tol = self.t.get("control_msgs/JointTolerance")
        tol = lambda v: [Tol(name=n, position=v, velocity=0.0, acceleration=0.0) for n in NAMES] \
            if v else []
        JT = self.t.get("trajectory_msgs/JointTrajectory")
        MJT = self.t.get("trajectory_msgs/MultiDOFJointTrajectory")
        Header = self.t.get("std_msgs/Header")
        empty_header = Header(stamp=self.Time(sec=0, nanosec=0), frame_id="")
        return self.Goal(
            trajectory=JT(header=empty_header, joint_names=list(NAMES), points=points),
            multi_dof_trajectory=MJT(header=empty_header, joint_names=[], points=[]),
            path_tolerance=tol(path_tol), component_path_tolerance=[],
            goal_tolerance=tol(goal_tol), component_goal_tolerance=[],
            goal_time_tolerance=D(sec=goal_time_s, nanosec=0)), to

    def send(self, goal):
        gid = self.UUID(uuid=list(os.urandom(16)))
        seq = self.send_goal.send(goal_id=gid, goal=goal)
        r = self.send_goal.reply(seq, 10.0)
        return gid, (r.accepted if r is not None else None)

    def result(self, gid, timeout):
        seq = self.get_result.send(goal_id=gid)
        r = self.get_result.reply(seq, timeout)
        if r is None:
            return None
        return {"status": r.status, "error_code": r.result.error_code,
                "error_string": r.result.error_string}

    def feedback_of(self, gid):
        out = []
        for m in self.feedback.take(N=1000):
            if hasattr(m, "goal_id") and list(m.goal_id.uuid) == list(gid.uuid):
                out.append(m.feedback)
        return out

    def device_mode(self):
        last = None
        for m in self.device.read(N=100):
            if hasattr(m, "mode"):
                last = m
        return None if last is None else last.mode


def run(c: Client, beyond_elbow_deg: float) -> dict:
    out = {}
    q0, _ = c.arm()
    here = [math.degrees(x) for x in q0]
    # 1. Past the patient's range: refused with the code and the reason, nothing moves.
    far, _ = c.goal(here[:3] + [beyond_elbow_deg], 3.0)
    gid, accepted = c.send(far)
    r = c.result(gid, 10.0)
    q1, _ = c.arm()
    out["beyond_range"] = dict(accepted=accepted, **(r or {}),
                               moved_deg=max(abs(math.degrees(a - b)) for a, b in zip(q0, q1)))
    # 2. A valid reach with tolerances; a second goal while it plays is rejected.
    target_deg = [here[0] - 10, here[1] + 10, here[2] + 5, here[3] - 15]
    g, target = c.goal(target_deg, 3.0, path_tol=0.1, goal_tol=0.02)
    t0 = time.monotonic()
    gid, accepted = c.send(g)
    time.sleep(1.0)
    second, _ = c.goal(target_deg, 3.0)
    _, second_accepted = c.send(second)
    r = c.result(gid, 30.0)
    elapsed = time.monotonic() - t0
    fb = c.feedback_of(gid)
    q_end, _ = c.arm()
    err = [max(abs(e) for e in f.error.positions) for f in fb if f.error.positions]
    stamps = [f.header.stamp.sec + f.header.stamp.nanosec * 1e-9 for f in fb]
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0]) if len(stamps) > 1 else 0.0
    out["reach"] = dict(
        accepted=accepted, **(r or {}), seconds=round(elapsed, 2),
        feedback=len(fb), feedback_hz=round(rate, 1),
        feedback_joint_names=list(fb[0].joint_names) if fb else [],
        max_feedback_error_deg=round(math.degrees(max(err)), 3) if err else None,
        final_error_deg=round(max(abs(math.degrees(a - b)) for a, b in zip(q_end, target)), 3),
        second_goal_accepted=second_accepted)
    # 3. Cancelled mid-motion: a gradual stop, then hold.
    back, _ = c.goal(here, 3.0)
    gid, accepted = c.send(back)
    time.sleep(1.5)  # the reach's top speed: it starts at once, from the arm's posture
    _, moving = c.arm()
    info = c.GoalInfo(goal_id=gid, stamp=c.Time(sec=0, nanosec=0))
    seq = c.cancel.send(goal_info=info)
    cr = c.cancel.reply(seq, 5.0)
    r = c.result(gid, 15.0)
    time.sleep(0.3)
    _, qd_after = c.arm()
    out["cancel"] = dict(
        accepted=accepted, **(r or {}),
        cancel_return_code=None if cr is None else cr.return_code,
        goals_canceling=0 if cr is None else len(cr.goals_canceling),
        speed_when_cancelled=round(max(abs(v) for v in moving), 3),
        speed_after=round(max(abs(v) for v in qd_after), 4),
        device_mode_after=c.device_mode())
    # 4. As joint_trajectory_controller plays them: MoveIt's shape (the posture at 0 s, the
    # target at 2 s) and the target alone at 2 s both arrive at 2 s, with the default goal
    # tolerances and goal_time_tolerance 0 (wait until met).
    q0, _ = c.arm()
    here = [math.degrees(x) for x in q0]
    for name, points, to in [("moveit_shaped", 2, [here[0] + 8, here[1], here[2], here[3] + 12]),
                             ("one_point", 1, here)]:
        g, target = c.goal(to, 2.0, points=points, goal_time_s=0)
        q_start, _ = c.arm()
        t0 = time.monotonic()
        gid, accepted = c.send(g)
        r = c.result(gid, 40.0)
        elapsed = time.monotonic() - t0
        q_end, _ = c.arm()
        out[name] = dict(
            accepted=accepted, **(r or {}), seconds=round(elapsed, 2),
            moved_deg=round(max(abs(math.degrees(a - b)) for a, b in zip(q_end, q_start)), 2),
            final_error_deg=round(max(abs(math.degrees(a - b)) for a, b in zip(q_end, target)), 3))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--action", required=True)
    ap.add_argument("--beyond-elbow-deg", type=float, default=110.0)
    args = ap.parse_args()
    os.environ.setdefault("CYCLONEDDS_URI", cyclone_uri(args.domain))
    c = Client(DomainParticipant(args.domain), args.action)
    if not c.ready(15.0):
        print(json.dumps({"error": "the action server's endpoints did not match"}), flush=True)
        return 2
    print(json.dumps(run(c, args.beyond_elbow_deg)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
