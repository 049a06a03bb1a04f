# Ask the simulator's virtual therapist to demonstrate an exercise (topic /agree/sim/demonstrate).
# The therapist moves the arm as a person would; put the device in transparent mode first, or it
# works against the device's controller.

std_msgs/Header header
string exercise                  # reach_table | hand_to_mouth | reach_bottle | leg_to_shoulder | circle
uint32 repetitions
