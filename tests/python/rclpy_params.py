#!/usr/bin/env python3
"""ROS 2's own rclpy on its default middleware (rmw_fastrtps_cpp), as `ros2 param` reaches a
node: get, describe and set through the node's parameter services.

  rclpy_params.py --node /agree_impedance_player --get NAME --set NAME=JSON_VALUE

Prints one JSON object: the rmw, the value got, the description, the set's result and the value
read back. ROS_DOMAIN_ID chooses the domain. Run it only inside scripts/netns-run.
"""
import argparse
import json
import sys

import rclpy
from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import DescribeParameters, GetParameters, SetParameters

TIMEOUT_S = 10.0


def value_json(v):
    kinds = {
        ParameterType.PARAMETER_BOOL: "bool_value",
        ParameterType.PARAMETER_INTEGER: "integer_value",
        ParameterType.PARAMETER_DOUBLE: "double_value",
        ParameterType.PARAMETER_STRING: "string_value",
        ParameterType.PARAMETER_DOUBLE_ARRAY: "double_array_value",
        ParameterType.PARAMETER_INTEGER_ARRAY: "integer_array_value",
    }
    field = kinds.get(v.type)
    if field is None:
        return {"type": v.type}
    x = getattr(v, field)
    return list(x) if not isinstance(x, (bool, int, float, str)) else x


def value_msg(x):
    v = ParameterValue()
    if isinstance(x, bool):
        v.type, v.bool_value = ParameterType.PARAMETER_BOOL, x
    elif isinstance(x, int):
        v.type, v.integer_value = ParameterType.PARAMETER_INTEGER, x
    elif isinstance(x, float):
        v.type, v.double_value = ParameterType.PARAMETER_DOUBLE, x
    elif isinstance(x, str):
        v.type, v.string_value = ParameterType.PARAMETER_STRING, x
    else:
        v.type, v.double_array_value = ParameterType.PARAMETER_DOUBLE_ARRAY, [float(e) for e in x]
    return v


def call(node, srv_type, name, request):
    client = node.create_client(srv_type, name)
    if not client.wait_for_service(timeout_sec=TIMEOUT_S):
        raise SystemExit(f"{name}: not available in {TIMEOUT_S} s")
    future = client.call_async(request)
    rclpy.spin_until_future_complete(node, future, timeout_sec=TIMEOUT_S)
    if not future.done():
        raise SystemExit(f"{name}: no reply in {TIMEOUT_S} s")
    return future.result()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--node", required=True)
    ap.add_argument("--get", required=True)
    ap.add_argument("--set", required=True)
    a = ap.parse_args()
    set_name, set_value = a.set.split("=", 1)
    rclpy.init()
    node = rclpy.create_node("agree_rclpy_param_peer")
    try:
        got = call(node, GetParameters, f"{a.node}/get_parameters",
                   GetParameters.Request(names=[a.get]))
        described = call(node, DescribeParameters, f"{a.node}/describe_parameters",
                         DescribeParameters.Request(names=[a.get]))
        d = described.descriptors[0]
        ranges = [[r.from_value, r.to_value] for r in d.floating_point_range]
        p = Parameter(name=set_name, value=value_msg(json.loads(set_value)))
        set_result = call(node, SetParameters, f"{a.node}/set_parameters",
                          SetParameters.Request(parameters=[p])).results[0]
        back = call(node, GetParameters, f"{a.node}/get_parameters",
                    GetParameters.Request(names=[set_name]))
        print(json.dumps({
            "rmw": rclpy.get_rmw_implementation_identifier(),
            "got": [value_json(v) for v in got.values],
            "described": {"name": d.name, "read_only": d.read_only, "range": ranges},
            "set": {"successful": set_result.successful, "reason": set_result.reason},
            "back": [value_json(v) for v in back.values],
        }))
    finally:
        node.destroy_node()
        rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
