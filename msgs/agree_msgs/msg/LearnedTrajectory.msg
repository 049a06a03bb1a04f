# A trajectory learned from demonstrations (topic /agree/learned_trajectory).

string METHOD_HMM=hmm
string METHOD_TEP=tep
string METHOD_POLY=poly

std_msgs/Header header
string exercise
string method                    # one of METHOD_*
trajectory_msgs/JointTrajectory trajectory
TrajectoryMetrics metrics
