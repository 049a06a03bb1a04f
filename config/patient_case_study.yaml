# Seed 000's case-study patient (its Table 1 and §4), mapped onto AGREE's four joints.
# Angles in degrees with the signs of config/agree_model.yaml: negative abduction raises the arm
# sideways, negative flexion raises it forward, negative rotation is internal, positive elbow is
# flexion. 0 is the arm hanging straight down.
#
# From the paper: shoulder flexion 90 deg, shoulder abduction 120 deg, elbow flexion 90 deg,
# V_m 0.45 m/s (the patient), V_a 0.6 m/s (healthy people).
# Chosen here (the paper gives none of these):
# - the other side of each range: 30 deg extension, 10 deg adduction, no elbow hyperextension;
# - shoulder rotation from the ranges of daily activities (Gates et al. 2016): -55 to 79 deg;
# - the limiting posture, at which the target lattice is centred: 80 % of the flexion and elbow
#   limits (where Eq. 5 peaks), a little abduction, neutral rotation;
# - the start posture: arm resting forward of the body, elbow flexed, as on AGREE's arm rest;
# - the limb length: absent, so the arm model's (upper arm + forearm + hand, 0.651 m).
patient_id: case_study
joints:
  shoulder_abduction: {min_deg: -120.0, max_deg: 10.0}
  shoulder_flexion:   {min_deg: -90.0,  max_deg: 30.0}
  shoulder_rotation:  {min_deg: -55.0,  max_deg: 79.0}
  elbow_flexion:      {min_deg: 0.0,    max_deg: 90.0}
limiting_posture_deg:
  shoulder_abduction: -20.0
  shoulder_flexion: -72.0
  shoulder_rotation: 0.0
  elbow_flexion: 72.0
start_posture_deg:
  shoulder_abduction: -10.0
  shoulder_flexion: -20.0
  shoulder_rotation: 0.0
  elbow_flexion: 80.0
max_hand_speed: 0.45      # m/s, V_m
healthy_hand_speed: 0.6   # m/s, V_a
