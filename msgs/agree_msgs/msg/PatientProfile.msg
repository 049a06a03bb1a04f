# A patient's assessed limits (topic /agree/patient_profile, latched).
# Per-joint arrays have the length and order of joint_names.

std_msgs/Header header
string patient_id
string[] joint_names
float64[] min_position          # rad, lower end of the patient's range per joint
float64[] max_position          # rad, upper end of the patient's range per joint (theta_max)
float64[] limiting_posture      # rad, posture at the limits, start of the target lattice
float64[] start_posture         # rad, where the exercises start; empty: the receiver keeps its own
float64 max_hand_speed          # m/s, V_m: the patient's maximum hand speed
float64 healthy_hand_speed      # m/s, V_a: a healthy person's average hand speed
float64 limb_length             # m, l: shoulder to hand
