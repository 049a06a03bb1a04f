# Request a device mode from the exoskeleton (topic /agree/mode).
# An e-stop is engaged on /agree/estop; MODE_ESTOP here engages it too. Leaving e-stop needs
# /agree/estop false first; the device then stays in hold until the next ModeCommand.

uint8 MODE_TRANSPARENT=0   # gravity + friction compensation: the therapist moves the arm
uint8 MODE_IMPEDANCE=1     # follow ImpedanceCommand setpoints on /agree/impedance_command
uint8 MODE_HOLD=2          # stiff hold of the posture at the time of the switch
uint8 MODE_ESTOP=3         # motors off / damped stop, latched until reset

std_msgs/Header header
uint8 mode
string requested_by        # node name of the requester, reported in ExoStatus
