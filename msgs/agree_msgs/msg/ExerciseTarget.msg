# The exercise the scheduler chose next (topic /agree/exercise_target).

std_msgs/Header header
string patient_id
string exercise                 # exercise name, e.g. reach_table
uint32 target_id                # index of the target in the patient's lattice
uint32 level                    # position on the difficulty ladder, 0 = easiest
uint32 level_count              # number of levels on the ladder
geometry_msgs/Point position    # m, hand target in the device base frame
float64 difficulty              # m, distance from the device end point to the target
