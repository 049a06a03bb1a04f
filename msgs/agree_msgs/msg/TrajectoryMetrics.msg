# Quality figures of a trajectory. Per-joint arrays follow the trajectory's joint_names.

float64[] end_point_error        # rad, final point minus the demonstrations' mean final point
float64 hand_end_point_error     # m, the same through the AGREE kinematics
float64[] njs                    # normalized jerk score (dimensionless)
float64[] mean_jerk              # rad/s^3
float64[] sparc                  # spectral arc length (dimensionless, closer to 0 is smoother)
float64[] ldlj                   # log dimensionless jerk
float64 shoulder_elbow_delay     # s, elbow start time minus shoulder start time
float64 computation_time         # s, wall time spent producing the trajectory
