#!/usr/bin/env python3
"""Forward kinematics of a URDF by an independent parser (yourdfpy), against the suite's own.

  urdf_fk.py ROBOT.urdf POINTS.csv
      POINTS.csv: a header of joint names then `hand_x,hand_y,hand_z`; one row per posture (rad)
      with where the suite puts the hand (m, in base_link).
Prints one JSON line: the number of postures and the largest distance, in mm, between the URDF's
`hand` link origin and the suite's hand.
"""
import csv
import json
import sys

import numpy as np
import yourdfpy


def main() -> int:
    robot = yourdfpy.URDF.load(sys.argv[1], load_meshes=False, build_collision_scene_graph=False)
    with open(sys.argv[2], newline="") as f:
        rows = list(csv.reader(f))
    header, rows = rows[0], rows[1:]
    joints = header[:-3]
    worst, at = 0.0, None
    for row in rows:
        values = [float(x) for x in row]
        robot.update_cfg(dict(zip(joints, values[:-3])))
        hand = robot.get_transform("hand", "base_link")[:3, 3]
        d = float(np.linalg.norm(hand - np.array(values[-3:])))
        if d > worst:
            worst, at = d, values
    print(json.dumps({"postures": len(rows), "joints": joints, "max_mm": worst * 1e3,
                      "worst_posture": at}), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
