# A simulated therapy session on AGREE, the suite's main command:
#   agree_launch launch_scripts/therapy_session.launch.yaml [output:=DIR] [scheduled_exercises:=N]
# 1. The simulator's virtual therapist demonstrates `exercise` `repetitions` times (5) in transparent mode; the
#    recorder cuts the repetitions out of /joint_states and publishes them as a DemonstrationSet.
# 2. The learner learns them (hmm; tep and poly for the report's comparison).
# 3. The scheduler trains a policy for the patient's profile and offers targets from its ladder.
# 4. The player plays the learned exercise, then each target the session approves, on the
#    simulator's virtual patient; each outcome moves the patient up or down the ladder.
# 5. The recorder keeps every topic in one bag; the session writes the report and ends the launch.
#    The state publisher gives the arm's URDF, TF and the exercise's markers for RViz and Foxglove;
#    with `view:=true` the live view serves them to Foxglove on ws://localhost:8765.
# With `assessment:=true` the session begins with the active assessment: the simulator's virtual
# patient moves each joint as far, then as fast, as comfortable, guided by prompts; the recorder
# measures the profile (profile.yaml, published on /agree/patient_profile) and the scheduler's
# ladder is built from it instead of `profile` (shown beside it in the report).
# Everything lands in `output`: bag/, learner/, scheduler/ (the patient's state), report/.
# Secured (SROS2): `secure:=true keystore:=DIR` runs every node in its enclave of DIR (made by
# `agree_security generate_artifacts -k DIR -p config/therapy_session.policy.xml`), Enforce.
# Across two hosts: the device host runs the simulator and the player (`clinic:=false`), the
# clinic host the rest (`device:=false`); both with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET. The
# session ends the clinic's launch; the device's runs until it is stopped (Ctrl-C).
# Installed (scripts/install-ament PREFIX): `agree_launch agree_session therapy_session.launch.yaml`,
# as `ros2 launch` resolves it; its parameter files are found through $(dirname) either way.
launch:
- arg: {name: output, default: "sessions/$(anon therapy)", description: "directory of this session's bag, learner output, patient state and report"}
- arg: {name: exercise, default: reach_table, description: "what the therapist demonstrates (config/exo_sim.yaml: therapist.exercises)"}
- arg: {name: repetitions, default: "5", description: "how often the therapist demonstrates the exercise: the recorder's set, the demonstrations the learner uses and the session expects"}
- arg: {name: scheduled_exercises, default: "8", description: "exercises from the scheduler's ladder after the learned one"}
- arg: {name: profile, default: "$(dirname)/../config/patient_case_study.yaml", description: "the patient's assessed profile (with assessment:=true, the one shown beside the measured profile)"}
- arg: {name: assessment, default: "false", description: "true: begin with the active assessment and build the ladder from the measured profile"}
- arg: {name: patient, default: patient, description: "the assessed patient's id (with assessment:=true): names the patient's state"}
- arg: {name: state_dir, default: "$(var output)/scheduler", description: "the scheduler's patient state; point it at a lasting directory to continue a patient's progress across sessions"}
- arg: {name: params_file, default: "$(dirname)/../config/therapy_session.yaml", description: "the session's parameter file: what each node does differently from its own defaults"}
- arg: {name: log_level, default: info, description: "log level of every node"}
- arg: {name: secure, default: "$(env ROS_SECURITY_ENABLE false)", description: "true: every node joins DDS-Security (SROS2) with its enclave"}
- arg: {name: keystore, default: "$(env ROS_SECURITY_KEYSTORE keystore)", description: "the SROS2 keystore of a secured session"}
- arg: {name: strategy, default: "$(env ROS_SECURITY_STRATEGY Enforce)", description: "Enforce: a node whose enclave files are missing or invalid refuses to start; Permissive: it runs unsecured"}
- arg: {name: device, default: "true", description: "start the device's nodes here: the simulator and the impedance player"}
- arg: {name: clinic, default: "true", description: "start the clinic's nodes here: recorder, learner, scheduler, state publisher and session"}
- arg: {name: visualize, default: "$(var clinic)", description: "start the state publisher (URDF, TF, markers for RViz and Foxglove); it reads the 1 kHz joint states"}
- arg: {name: view, default: "false", description: "start the live view: the session in Foxglove on ws://view_host:view_port, no ROS installation needed where it is shown"}
- arg: {name: view_host, default: 127.0.0.1, description: "the live view's address: localhost unless set (another is served with a warning)"}
- arg: {name: view_port, default: "8765", description: "the live view's port (Foxglove's default)"}
- arg: {name: realtime, default: "false", description: "true: the simulator's control loop and the player's setpoint loop on SCHED_FIFO with memory locked (where allowed; else a warning), as on a device host"}
- set_env: {name: ROS_SECURITY_ENABLE, value: "$(var secure)"}
- set_env: {name: ROS_SECURITY_KEYSTORE, value: "$(var keystore)"}
- set_env: {name: ROS_SECURITY_STRATEGY, value: "$(var strategy)"}

# Managed, as the player below: the launcher configures the device, the recorder and the player
# in this order, then activates them in this order (as nav2's lifecycle manager does); a
# transition that fails stops the launch, naming the node and the reason.
- lifecycle_node:
    pkg: agree_exo_sim
    exec: agree_exo_sim
    if: "$(var device)"
    name: agree_exo_sim
    autostart: "true"
    param:
    - {from: "$(var params_file)"}
    - {name: realtime, value: "$(var realtime)"}
    args: "--ros-args --log-level $(var log_level) --enclave /agree/exo_sim"

- lifecycle_node:
    pkg: agree_recorder
    exec: agree_recorder
    if: "$(var clinic)"
    name: agree_recorder
    autostart: "true"
    param:
    - {name: output, value: "$(var output)/bag"}
    # Every topic of the suite; the recorder writes the DemonstrationSet it publishes itself.
    - name: topics
      value: [/joint_states, /agree/status, /agree/mode, /agree/impedance_command, /agree/estop, /agree/estop_release,
              /agree/learned_trajectory, /agree/patient_profile, /agree/exercise_target,
              /agree/planned_trajectory, /agree/session/approved_trajectory,
              /agree/exercise_outcome, /agree/sim/demonstrate, /agree/assessment/prompt, /agree/sim/assess,
              /robot_description, /tf, /tf_static, /agree/markers, /diagnostics]
    - {name: assessment.enabled, value: "$(var assessment)"}
    - {name: assessment.ask_simulator, value: true}
    - {name: assessment.patient_id, value: "$(var patient)"}
    - {name: assessment.profile_out, value: "$(var output)/profile.yaml"}
    - {name: session.enabled, value: true}
    - {name: session.ask_simulator, value: true}
    - {name: session.exercise, value: "$(var exercise)"}
    - {name: session.repetitions, value: "$(var repetitions)"}
    - {from: "$(var params_file)"}
    args: "--ros-args --log-level $(var log_level) --enclave /agree/recorder"

- node:
    pkg: agree_hmm_learner
    exec: agree_hmm_learner
    if: "$(var clinic)"
    name: agree_hmm_learner
    param:
    - {name: output_dir, value: "$(var output)/learner"}
    - {name: max_demonstrations, value: "$(var repetitions)"}
    - {from: "$(var params_file)"}
    args: "--ros-args --log-level $(var log_level) --enclave /agree/hmm_learner"

- node:
    pkg: agree_rl_scheduler
    exec: agree_rl_scheduler
    if: "$(var clinic)"
    name: agree_rl_scheduler
    param:
    - {name: profile_file, value: "$(var profile)"}
    - {name: wait_for_assessment, value: "$(var assessment)"}
    - {name: state_dir, value: "$(var state_dir)"}
    - {from: "$(var params_file)"}
    args: "--ros-args --log-level $(var log_level) --enclave /agree/rl_scheduler"

# Managed: configured after the device and the recorder, activated after them.
- lifecycle_node:
    pkg: agree_impedance_player
    exec: agree_impedance_player
    if: "$(var device)"
    name: agree_impedance_player
    autostart: "true"
    param:
    - {from: "$(var params_file)"}
    - {name: realtime, value: "$(var realtime)"}
    # Scheduled exercises start when the session approves them.
    remap:
    - {from: /agree/planned_trajectory, to: /agree/session/approved_trajectory}
    args: "--ros-args --log-level $(var log_level) --enclave /agree/impedance_player"

- node:
    pkg: agree_state_publisher
    exec: agree_state_publisher
    if: "$(var visualize)"
    name: agree_state_publisher
    args: "--ros-args --log-level $(var log_level) --enclave /agree/state_publisher"

- node:
    pkg: agree_view
    exec: agree_view
    if: "$(var view)"
    name: agree_view
    param:
    - {name: host, value: "$(var view_host)"}
    - {name: port, value: "$(var view_port)"}
    args: "--ros-args --log-level $(var log_level) --enclave /agree/view"

- node:
    pkg: agree_session
    exec: agree_session
    if: "$(var clinic)"
    name: therapy_session
    param:
    - {name: report_dir, value: "$(var output)/report"}
    - {name: bag, value: "$(var output)/bag"}
    - {name: learner_output_dir, value: "$(var output)/learner"}
    - {name: scheduled_exercises, value: "$(var scheduled_exercises)"}
    - {name: demonstrations, value: "$(var repetitions)"}
    - {name: assessment, value: "$(var assessment)"}
    - {name: assessment_profile, value: "$(var output)/profile.yaml"}
    - {name: previous_profile, value: "$(var profile)"}
    - {from: "$(var params_file)"}
    args: "--ros-args --log-level $(var log_level) --enclave /agree/session"
    # The session's end is the launch's end.
    on_exit: shutdown
