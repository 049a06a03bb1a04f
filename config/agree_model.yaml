# AGREE exoskeleton + human arm model, shared by every node that needs kinematics or dynamics
# (agree_exo_sim, agree_hmm_learner, agree_rl_scheduler, agree_impedance_player).
# AGREE's link masses and exact geometry are not public: the robot values below are plausible
# estimates for a 4-DOF upper-limb exoskeleton, kept here so they can be changed without code.
#
# Base frame (seed 000): origin at the shoulder joint centre, z up (feet to head), x to the patient's
# left, y posterior. Right arm. At q = 0 the arm hangs straight down.
# Joint signs follow the HuG-MP demonstrations: negative abduction raises the arm sideways, negative
# flexion raises it forward, negative rotation is internal rotation, positive elbow is flexion.
/**:
  ros__parameters:
    model:
      joint_names: [shoulder_abduction, shoulder_flexion, shoulder_rotation, elbow_flexion]
      gravity: 9.81                       # m/s^2 (range 0..20)
      # Modified DH (Craig): T = RotX(alpha) TransX(a) RotZ(sign q + offset) TransZ(d).
      # Joint 3's d is the upper-arm length and the hand point lies forearm + hand_offset along the
      # forearm: AGREE's links are adjusted to the patient, so these come from `human` below.
      dh:
        alpha_deg: [-90.0, -90.0, 90.0, -90.0] # (range -180..180)
        a: [0.0, 0.0, 0.0, 0.0]           # m (range -1..1)
        d: [0.0, 0.0, 0.0, 0.0]           # m, added to the patient-derived lengths (range -1..1)
        offset_deg: [90.0, 90.0, 0.0, -90.0] # (range -180..180)
        sign: [-1.0, -1.0, 1.0, 1.0]         # (range -1..1)
      # Robot links, each in its own DH frame: mass kg, centre of mass m, principal inertia kg m^2.
      links:
        shoulder_abduction:
          mass: 1.2                       # kg (range 0..20)
          com: [0.0, -0.05, -0.05]        # m (range -1..1)
          inertia: [0.006, 0.006, 0.004]  # kg m^2 (range 0..1)
        shoulder_flexion:
          mass: 1.0                       # kg (range 0..20)
          com: [0.0, 0.0, 0.04]           # m (range -1..1)
          inertia: [0.004, 0.004, 0.003]  # kg m^2 (range 0..1)
        shoulder_rotation:
          mass: 0.9                       # kg (range 0..20)
          com: [0.0, 0.0, -0.15]          # m (range -1..1)
          inertia: [0.008, 0.008, 0.002]  # kg m^2 (range 0..1)
        elbow_flexion:
          mass: 0.6                       # kg (range 0..20)
          com: [0.12, 0.0, 0.0]           # m (range -1..1)
          inertia: [0.001, 0.004, 0.004]  # kg m^2 (range 0..1)
      # Reflected motor + gearbox inertia per joint, kg m^2.
      armature: [0.02, 0.02, 0.01, 0.01] # (range 0..1)
      # Viscous friction of each joint's motor and gearbox, N m s/rad (the simulator's arm has it;
      # the player counts on it when it checks the damping the drive renders stably, see drive).
      viscous_friction: [0.3, 0.3, 0.15, 0.15] # (range 0..10)
      # The device's software limits, as its controller enforces them: what any planner or player
      # may command. The simulator's mechanical stops (config/exo_sim.yaml) lie its soft_margin_deg
      # outside these; the simulator refuses to start when the two files disagree.
      limits:
        min_deg: [-97.0, -97.0, -72.0, 3.0]       # (range -180..180)
        max_deg: [7.0, 7.0, 42.0, 125.0]          # (range -180..180)
        max_velocity: [3.5, 3.5, 3.5, 3.5]        # rad/s: above it the device faults to hold (range 0.01..20)
        max_acceleration: [15.0, 15.0, 15.0, 15.0] # rad/s^2 a trajectory may ask (chosen: about 3x a brisk reach) (range 0.01..200)
        # Share of those speeds and accelerations a planned or played trajectory may use, the rest
        # a margin below the device's fault: the scheduler checks its plans and the player its
        # trajectories against the same share.
        trajectory_share: 0.5                      # (range 0.05..1)
      # The device's joint controller: it closes the impedance loop at control_rate_hz with joint
      # rates from an alpha-beta tracker on the encoders (velocity_cutoff_hz). Its lag bounds the
      # damping the device renders stably where the arm's inertia is small; the player lowers a
      # mode's damping there (agree_model::drive). The simulator's drive is this one.
      drive:
        control_rate_hz: 1000.0           # (range 100..100000)
        velocity_cutoff_hz: 25.0          # (range 0.1..25000)
    human:
      height_m: 1.75                      # (range 0.5..2.5)
      mass_kg: 75.0                       # (range 10..250)
      hand_offset_m: 0.07                 # wrist to the hand's grip point (range 0..0.3)
      # Winter's anthropometric tables: length as a fraction of height, mass as a fraction of body
      # mass, centre of mass from the proximal joint and radius of gyration about it as fractions of
      # the segment length; axial_rg: radius of gyration about the long axis.
      upper_arm:    {length: 0.186, mass: 0.028, com: 0.436, rg: 0.322, axial_rg: 0.10} # (range 0..1)
      forearm_hand: {length: 0.146, mass: 0.022, com: 0.682, rg: 0.468, axial_rg: 0.10} # (range 0..1)
