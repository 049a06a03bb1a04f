# One impedance setpoint for every joint (topic /agree/impedance_command, 1 kHz).
# The device applies tau = K (q_ref - q) + D (qd_ref - qd) + g(q) + tau_ff, saturated.
# All arrays have the length and order of joint_names.

std_msgs/Header header
string[] joint_names
float64[] position            # rad, q_ref
float64[] velocity            # rad/s, qd_ref
float64[] stiffness           # N m / rad, K (diagonal)
float64[] damping             # N m s / rad, D (diagonal)
float64[] feedforward_torque  # N m, tau_ff
