# agree_session (the therapy session's conductor): documented defaults (embedded in the binary;
# override with --params-file or -p). launch_scripts/therapy_session.launch.yaml sets the paths.
/**:
  ros__parameters:
    # Where the report goes (report.md and its SVG plots); empty = ./therapy_session_report.
    report_dir: ""
    # The session bag the recorder writes (only named in the report and the summary).
    bag: ""
    # The learner's output_dir: its comparison of hmm, tep and poly for the report.
    learner_output_dir: ""
    # /diagnostics, once a second: a subscription is a warning (an error) when it lost more
    # than this share of its samples in the last second (sequence gaps).
    diagnostics:
      lost_warn_ratio: 0.01      # (range 0..1)
      lost_error_ratio: 0.1      # (range 0..1)
    # The script.
    demonstrations: 5            # repetitions the therapist demonstrates (the recorder's session.repetitions) (range 1..50)
    play_learned: true           # play the learned exercise once before the scheduled ones
    scheduled_exercises: 4       # exercises from the scheduler's ladder after the learned one (range 0..100)
    rest_between_s: 1.0          # the patient rests this long between exercises, s (range 0.2..600)
    # Waits. A session that runs out of time writes its report anyway and exits non-zero.
    timeout_s: 170.0             # the whole session beyond the approved plans' durations (range 1..86400)
    exercise_timeout_s: 30.0     # an approved exercise's outcome is due this long after its plan's duration (range 0..3600)
    closing_wait_s: 3.0          # after the last exercise: for the scheduler's next level (range 0..600)
    health_wait_s: 1.5           # after the last exercise, at least: every node's next /diagnostics report (range 0..60)
    comparison_wait_s: 30.0      # after the last exercise: for the learner's comparison files (range 0..3600)
    # The active assessment first (the launch argument assessment:=true): the session waits for
    # the recorder's measured PatientProfile, then teaching begins; timeout_s counts from then.
    assessment: false
    assessment_timeout_s: 600.0  # (range 0..86400)
    assessment_profile: ""       # the measured profile's YAML (the recorder's), for the report
    previous_profile: ""         # the profile the patient had before, shown beside the measured one
    # Safety: every impedance command is checked against the patient's range; on the first one
    # outside it the session sends /agree/estop until the device shows it (every 100 ms, at
    # most 5 s), and fails.
    estop_on_violation: true
