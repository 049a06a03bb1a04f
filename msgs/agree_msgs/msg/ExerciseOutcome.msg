# How one executed exercise went (topic /agree/exercise_outcome, player -> scheduler).
# Per-joint arrays have the length and order of joint_names.

uint8 RESULT_COMPLETED=0
uint8 RESULT_REJECTED=1          # trajectory failed validation, nothing moved
uint8 RESULT_ABORTED_TRACKING=2  # tracking error above threshold too long: hold
uint8 RESULT_ABORTED_TORQUE=3    # interaction torque above threshold too long: hold
uint8 RESULT_ESTOP=4             # e-stop during the exercise
uint8 RESULT_CANCELLED=5         # stopped by the operator or shutdown
uint8 RESULT_FAULT=6             # the device or the link failed (stale or incomplete joint
                                 # states, status lost, the device left impedance mode: its
                                 # watchdog or its own fault, a setpoint guard trip): hold.
                                 # Not the patient's doing: the ladder does not move on it.

uint8 PATIENT_PASSIVE=0          # the patient let the device move the arm
uint8 PATIENT_FOLLOWED=1         # the patient helped the motion
uint8 PATIENT_RESISTED=2         # the patient worked against the motion

std_msgs/Header header
string patient_id
string exercise
uint32 target_id
uint8 result
string reason                    # what happened, in words (never empty since RESULT_FAULT)
string[] joint_names
float64[] rms_tracking_error     # rad
float64[] max_tracking_error     # rad
builtin_interfaces/Duration duration
float64 peak_interaction_torque  # N m, largest absolute interaction torque on any joint
uint8 patient_behaviour
float64 final_hand_error         # m, distance of the hand from the final point at the end
