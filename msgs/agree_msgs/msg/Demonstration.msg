# One repetition of an exercise as the therapist moved it.
# Samples are stored row-major to keep large demonstrations compact on the wire:
# sample i of joint j is at index i * joint_names.size() + j.

std_msgs/Header header           # stamp: start of the repetition
uint32 repetition                # 1-based, as `rep` in the HuG-MP CSV layout
string[] joint_names
float64[] sample_time            # s since header.stamp, strictly increasing, one per sample
float64[] position               # rad
float64[] velocity               # rad/s, same layout, or empty
float64[] effort                 # N m, measured interaction torque, same layout, or empty
