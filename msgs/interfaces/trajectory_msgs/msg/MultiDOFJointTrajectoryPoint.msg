geometry_msgs/Transform[] transforms

geometry_msgs/Twist[] velocities

geometry_msgs/Twist[] accelerations

builtin_interfaces/Duration time_from_start
