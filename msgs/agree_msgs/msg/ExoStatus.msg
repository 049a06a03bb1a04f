# Device state of the exoskeleton (topic /agree/status, latched: reliable + transient local).

uint8 MODE_TRANSPARENT=0
uint8 MODE_IMPEDANCE=1
uint8 MODE_HOLD=2
uint8 MODE_ESTOP=3

# Bits of `faults` (active now) and of `fault_history` (seen since start).
uint32 FAULT_JOINT_LIMIT=1         # a joint reached its software limit
uint32 FAULT_VELOCITY_LIMIT=2      # a joint exceeded its velocity limit
uint32 FAULT_TORQUE_LIMIT=4        # a commanded torque was saturated
uint32 FAULT_COMMAND_TIMEOUT=8     # impedance command missing longer than the watchdog: hold
uint32 FAULT_COMMAND_REJECTED=16   # a NaN or out-of-range command was rejected, never applied
uint32 FAULT_ESTOP=32              # e-stop engaged

std_msgs/Header header
string[] joint_names
uint8 mode
string mode_requested_by           # who asked for the current mode
uint32 faults
uint32 fault_history
string message                     # human-readable reason of the last fault or rejection
uint64 rejected_commands           # commands rejected since start
uint64 watchdog_trips              # command timeouts since start
uint64 late_cycles                 # control cycles that started later than one period
float64 loop_period_p50            # s, control loop period percentiles over the last second
float64 loop_period_p99            # s
float64 loop_period_max            # s
