# The repetitions of one exercise (topic /agree/demonstrations, recorder -> learner).

std_msgs/Header header
string exercise                  # exercise name, e.g. reach_table
string source                    # where the data came from, e.g. a bag or a HuG-MP set
Demonstration[] demonstrations
