# agree_exo_sim: documented defaults (embedded in the binary; override with --params-file or -p).
# Units are SI: rad, rad/s, s, Hz.
/**:
  ros__parameters:
    # Control and publishing rate of /joint_states.
    rate_hz: 1000.0
    # Joint names in device order (HuG-MP order and sign conventions).
    joint_names: [shoulder_abduction, shoulder_flexion, shoulder_rotation, elbow_flexion]
    # frame_id of the published JointState headers.
    frame_id: agree_base
    # Stop after this many control cycles (0 = run until SIGINT/SIGTERM).
    max_cycles: 0
    # Start the clock only when this many /joint_states subscribers have matched (0 = at once).
    wait_for_subscribers: 0
    # How long to wait for them before giving up with an error, s.
    wait_timeout_s: 30.0
    # Placeholder motion until the dynamic model lands: a slow sinusoid per joint around `center`.
    motion:
      center: [0.3, 0.4, 0.0, 1.0]
      amplitude: [0.2, 0.3, 0.1, 0.4]
      period_s: [6.0, 5.0, 7.0, 4.0]
