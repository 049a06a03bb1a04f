# One prompt of the active assessment (topic /agree/assessment/prompt), as the patient is shown it:
# a trial begins (move now), a trial ends (back to rest), or the protocol ends. A trial's samples
# are the /joint_states stamped from its START to its END.

uint8 START=0       # trial `trial` begins: the patient moves as `text` says
uint8 END=1         # trial `trial` is over: back to rest
uint8 FINISHED=2    # every trial was prompted
uint8 ABANDONED=3   # the protocol stopped early (`text` says why): only the trials so far count

std_msgs/Header header        # stamp: on the clock of /joint_states
uint8 event
uint32 trial                  # 0-based, in protocol order
uint32 trial_count            # trials in the protocol
string joint_name             # the joint the trial measures
string toward                 # min | max: the end of its range the movement goes toward
string effort                 # far (as far as comfortable, then hold) | fast (as fast as comfortable)
string text                   # the prompt in words
