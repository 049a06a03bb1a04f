# agree_rl_scheduler: documented defaults (embedded in the binary; override with --params-file or -p).
/**:
  ros__parameters:
    # Patient profile read at start; a PatientProfile on /agree/patient_profile replaces it
    # (a re-assessment). Relative paths are from the working directory.
    profile_file: config/patient_case_study.yaml
    # Start from the first PatientProfile received (the recorder's assessment, the launch
    # argument assessment:=true) instead of profile_file.
    wait_for_assessment: false
    # Trained policy directory (agree_rl_scheduler train --out DIR); empty = train at start.
    policy_dir: ""
    # Per-patient ladder state; empty = $ROS_HOME/agree_rl_scheduler (ROS_HOME defaults to ~/.ros).
    state_dir: ""
    exercise: reach_target
    # A completed exercise moves the patient up (Eq. 11) when the hand ended this close to the
    # target, m (seed 001's target circles are 6 cm across).
    success_tolerance_m: 0.03 # (range 0.005..0.2)
    # Publish the profile in use on /agree/patient_profile (latched), for the player.
    publish_profile: true
    # /diagnostics, once a second: a subscription is a warning (an error) when it lost more
    # than this share of its samples in the last second (sequence gaps).
    diagnostics:
      lost_warn_ratio: 0.01      # (range 0..1)
      lost_error_ratio: 0.1      # (range 0..1)
    # Seed 000 Eq. 3-4: lattice points around the hand at the limiting posture, inside r = l / 5
    # and |x - x0|, |y - y0|, |z - z0| <= box_steps * step_m.
    lattice:
      step_m: 0.05              # (range 0.005..0.5)
      box_steps: 2              # (range 1..10)
      limit_margin_deg: 2.0     # a target's posture keeps this far inside every limit (range 0..20)
    # The reaching task the agent learns and plans in.
    env:
      dt: 0.05                  # s, control period of the planner (20 Hz) (range 0.005..0.5)
      max_steps: 80             # longest reach, steps (4 s), unless reach_time_slack asks for more (range 1..10000)
      stretch_below_speed: 0.4  # m/s: a slower speed cap lengthens the step to dt x this / cap (range 0..5)
      reach_time_slack: 2.0     # a reach may take this many times its shortest at the speed cap (range 0..10)
      speed_fraction: 0.9       # fastest hand speed asked, as a share of V_m (range 0.05..1)
      max_hand_accel: 1.5       # m/s^2: gradual start, no jolt (range 0.01..20)
      max_swivel_rate: 0.8      # rad/s along the arm's redundant direction (range 0.01..10)
      max_joint_speed: 1.5      # rad/s (at most model.limits.max_velocity x trajectory_share) (range 0.01..10)
      max_joint_accel: 6.5      # rad/s^2 per step's ramp (range 0.01..100). The spline the player plays through the
                                # steps is smooth and peaks higher (most where it leaves rest): a plan
                                # that passes max_acceleration x trajectory_share is slowed to fit
      limit_margin_deg: 1.0     # the posture stays this far inside the patient's range (range 0..20)
      capture_radius: 0.02      # m: reached when this close... (range 0.001..0.05)
      capture_speed: 0.08       # m/s: ...and this slow; a quintic then stops on the target (range 0.001..1)
      start_jitter_deg: 3.0     # training only: random start offset per joint (range 0..30)
    train:
      algo: td3                 # td3 | ddpg
      seed: 1                   # (range 0..18446744073709551615)
      episodes: 1500            # at most (range 1..1000000)
      warmup_steps: 2000        # steps before learning starts (range 0..10000000)
      guided_episodes: 50       # first episodes driven by a noisy proportional reach (range 0..1000000)
      guide_noise: 0.3          # (range 0..2)
      eval_every: 25            # greedy evaluation over every target, episodes (range 1..100000)
      stop_when_all_reached: true
      jitter_share: 0.3         # episodes aimed near (not at) a lattice point (range 0..1)
      # m/s: the noise sigmas below and guide_noise are in action units, and an action's hand
      # unit is the patient's speed cap (env.speed_fraction x V_m). Above this cap they shrink
      # by speed / cap, so the noise in m/s stays what it is here (unscaled, a V_m 1.745 m/s
      # patient's noise drowned the 0.08 m/s capture speed: 0 of 61 targets).
      noise_reference_speed: 0.5 # (range 0.01..5)
      # Trainings at most, from seed, seed + 1, ...: until one plans every reachable target
      # (one with a reference plan that passes every check); the best is kept.
      attempts: 3                # (range 1..100)
      agent:
        hidden: [64, 64]         # (range 1..4096)
        actor_lr: 0.001          # (range 0.0000001..1)
        critic_lr: 0.001         # (range 0.0000001..1)
        gamma: 0.98              # (range 0.5..0.9999)
        tau: 0.005               # (range 0.00001..1)
        batch: 64                # (range 1..65536)
        buffer: 100000           # (range 1..100000000)
        policy_delay: 2         # TD3 (range 1..100)
        target_noise: 0.2       # TD3 target smoothing sigma... (range 0..2)
        target_noise_clip: 0.5  # ...and clip (range 0..5)
        exploration_sigma: 0.2  # Gaussian (TD3) or Ornstein-Uhlenbeck (DDPG) (range 0..2)
        ou_theta: 0.15          # (range 0..2)
