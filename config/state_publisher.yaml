# agree_state_publisher: documented defaults (embedded in the binary; override with --params-file or -p).
/**:
  ros__parameters:
    publish_frequency: 20.0       # /tf from /joint_states at most this often, Hz, as robot_state_publisher (range 1..1000)
    hand_path_s: 10.0             # the hand's path marker shows this much of the past, s (range 0..120)
    # The actuators' saturation, N m per joint: the URDF's effort limits (config/exo_sim.yaml's
    # joints.max_torque for the simulator).
    max_effort: [40.0, 40.0, 20.0, 20.0]  # (range 0.1..200)
