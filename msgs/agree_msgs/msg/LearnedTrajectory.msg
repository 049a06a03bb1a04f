# A trajectory learned from demonstrations (topic /agree/learned_trajectory).

string METHOD_HMM=hmm
string METHOD_TEP=tep
string METHOD_POLY=poly
string METHOD_PROMP=promp
string METHOD_DMP=dmp
string METHOD_GMR=gmr

std_msgs/Header header
string exercise
string method                    # one of METHOD_*
trajectory_msgs/JointTrajectory trajectory
TrajectoryMetrics metrics
