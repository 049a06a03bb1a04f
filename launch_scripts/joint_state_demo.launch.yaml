# A short check of the 1 kHz stream: the simulated exoskeleton publishes /joint_states and a
# second node reports the rate, lost samples and latency it receives, then the launch stops.
#   agree_launch launch_scripts/joint_state_demo.launch.yaml duration:=10
launch:
- arg: {name: duration, default: "5", description: "seconds to measure"}
- node:
    pkg: agree_exo_sim
    exec: agree_exo_sim
    name: agree_exo_sim
- node:
    pkg: agree_topic
    exec: agree_topic
    name: joint_state_monitor
    args: "hz /joint_states --duration $(var duration) --timeout 60"
    on_exit: shutdown
