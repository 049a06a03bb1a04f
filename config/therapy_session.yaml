# The simulated therapy session (launch_scripts/therapy_session.launch.yaml): what each node does
# differently from its own defaults in this session. One section per node, as a ROS 2 parameter
# file; the paths come from the launch file.

agree_exo_sim:
  ros__parameters:
    # The virtual patient: passive inside a comfortable range, with a stiff resistance past it.
    # External shoulder rotation beyond 5 deg hurts: the easiest six targets stay inside, the
    # seventh (level 6) needs 11 deg, the patient pushes back past the player's torque limit
    # (3 N m) and the ladder comes back down. The learned reach_table (internal rotation) and
    # the other joints stay inside.
    patient:
      comfortable_min_deg: [-80.0, -85.0, -50.0, 5.0]
      comfortable_max_deg: [5.0, 0.0, 5.0, 120.0]
      resistance_stiffness: 20.0    # N m/rad at the edge
      resistance_width_deg: 4.0
      voluntary_effort: 0.0

agree_recorder:
  ros__parameters:
    session:
      # A repetition ends after 0.2 s below stop_speed, but only back within 10 deg of where it
      # started: the slow-down and pause at a via posture (up to about 0.55 s below stop_speed)
      # cannot cut it in two, and the set goes out 0.2 s after the last one ends. Its end is
      # where the arm came to rest, whatever still_s: still_s only delays the set.
      segment:
        still_s: 0.2
        return_deg: 10.0

agree_hmm_learner:
  ros__parameters:
    method: hmm

agree_rl_scheduler:
  ros__parameters:
    train:
      algo: td3

agree_impedance_player:
  ros__parameters:
    require_profile: true

therapy_session:
  ros__parameters:
    rest_between_s: 1.0
