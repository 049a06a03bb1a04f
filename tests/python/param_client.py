#!/usr/bin/env python3
"""An independent client of rclcpp's parameter services on Cyclone DDS (rmw_cyclonedds's request
header), with the types built from the suite's rcl_interfaces files.

  param_client.py --domain D --node /agree_impedance_player --script STEPS_JSON

STEPS_JSON is a list of steps, each one of
  {"describe": [names]}  {"get": [names]}  {"list": []}
  {"set": {name: value}}  (value: bool, int, float, str or a list of one of them)
and the answer to each is printed, in order, as one JSON line, with the /parameter_events the
node published meanwhile. Run it only inside scripts/netns-run.
"""
import argparse
import json
import os
import pathlib
import random
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl.types import int64, uint64
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from cyclone_peer import cyclone_uri
from fjt_client import Service
from rosmsg import Types

MSGS = pathlib.Path(__file__).resolve().parents[2] / "msgs"
BOOL, INTEGER, DOUBLE, STRING = 1, 2, 3, 4
BOOL_ARRAY, INTEGER_ARRAY, DOUBLE_ARRAY, STRING_ARRAY = 6, 7, 8, 9


def value_msg(t, v):
    """A JSON value as rcl_interfaces/ParameterValue (all fields always sent)."""
    fields = dict(type=0, bool_value=False, integer_value=0, double_value=0.0, string_value="",
                  byte_array_value=[], bool_array_value=[], integer_array_value=[],
                  double_array_value=[], string_array_value=[])
    if isinstance(v, bool):
        fields.update(type=BOOL, bool_value=v)
    elif isinstance(v, int):
        fields.update(type=INTEGER, integer_value=v)
    elif isinstance(v, float):
        fields.update(type=DOUBLE, double_value=v)
    elif isinstance(v, str):
        fields.update(type=STRING, string_value=v)
    elif all(isinstance(x, bool) for x in v):
        fields.update(type=BOOL_ARRAY, bool_array_value=v)
    elif all(isinstance(x, int) for x in v):
        fields.update(type=INTEGER_ARRAY, integer_array_value=v)
    elif all(isinstance(x, (int, float)) for x in v):
        fields.update(type=DOUBLE_ARRAY, double_array_value=[float(x) for x in v])
    else:
        fields.update(type=STRING_ARRAY, string_array_value=v)
    return t.get("rcl_interfaces/ParameterValue")(**fields)


def value_json(m):
    return {BOOL: m.bool_value, INTEGER: m.integer_value, DOUBLE: m.double_value,
            STRING: m.string_value, BOOL_ARRAY: list(m.bool_array_value),
            INTEGER_ARRAY: list(m.integer_array_value),
            DOUBLE_ARRAY: list(m.double_array_value),
            STRING_ARRAY: list(m.string_array_value)}.get(m.type)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--domain", type=int, required=True)
    ap.add_argument("--node", required=True)
    ap.add_argument("--script", required=True)
    args = ap.parse_args()
    os.environ.setdefault("CYCLONEDDS_URI", cyclone_uri(args.domain))
    dp = DomainParticipant(args.domain)
    t = Types([MSGS, MSGS / "interfaces"])
    qos = Qos(Policy.Reliability.Reliable(max_blocking_time=duration(seconds=1)),
              Policy.History.KeepLast(1000),
              Policy.DataRepresentation(use_cdrv0_representation=True))
    head = {"client_guid": uint64, "sequence_number": int64}
    guid = random.getrandbits(64)
    services = {}
    for name in ("DescribeParameters", "GetParameters", "ListParameters", "SetParameters"):
        request, response = t.parts("rcl_interfaces", "srv", name)
        rq = t.struct("rcl_interfaces", name + "Rq", request,
                      f"rcl_interfaces::srv::dds_::{name}_Request_", head)
        rp = t.struct("rcl_interfaces", name + "Rp", response,
                      f"rcl_interfaces::srv::dds_::{name}_Response_", head)
        snake = "".join("_" + c.lower() if c.isupper() else c for c in name).lstrip("_")
        services[name] = Service(dp, qos, f"{args.node}/{snake}", rq, rp, guid)
    events = DataReader(dp, Topic(dp, "rt/parameter_events", t.get("rcl_interfaces/ParameterEvent"),
                                  qos=qos), qos=qos)
    deadline = time.monotonic() + 15
    while not all(s.matched() for s in services.values()) or not events.get_matched_publications():
        if time.monotonic() > deadline:
            print(json.dumps({"error": "the parameter services did not match"}), flush=True)
            return 2
        time.sleep(0.05)

    def call(name, **body):
        s = services[name]
        r = s.reply(s.send(**body), 10.0)
        if r is None:
            raise RuntimeError(f"{name}: no reply")
        return r

    answers = []
    for step in json.loads(args.script):
        (op, arg), = step.items()
        if op == "describe":
            r = call("DescribeParameters", names=arg)
            answers.append([{"name": d.name, "type": d.type, "description": d.description,
                             "read_only": d.read_only,
                             "range": [[x.from_value, x.to_value] for x in
                                       list(d.floating_point_range) + list(d.integer_range)]}
                            for d in r.descriptors])
        elif op == "get":
            answers.append([value_json(v) for v in call("GetParameters", names=arg).values])
        elif op == "list":
            r = call("ListParameters", prefixes=arg, depth=0)
            answers.append({"names": list(r.result.names), "prefixes": list(r.result.prefixes)})
        elif op == "set":
            P = t.get("rcl_interfaces/Parameter")
            params = [P(name=k, value=value_msg(t, v)) for k, v in arg.items()]
            r = call("SetParameters", parameters=params)
            answers.append([{"successful": x.successful, "reason": x.reason} for x in r.results])
    time.sleep(0.5)
    seen = [{"node": e.node, "changed": [p.name for p in e.changed_parameters]}
            for e in events.take(N=1000) if hasattr(e, "node")]
    print(json.dumps({"answers": answers, "events": seen}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
