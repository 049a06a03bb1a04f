<?xml version="1.0" encoding="UTF-8"?>
<!-- SROS2 policy of the therapy session (policy format 0.2.0, as `ros2 security create_permission`
     reads it): one enclave per node, least privilege.
     - Only the player publishes /agree/impedance_command; only the device publishes /joint_states
       and /agree/status.
     - Everyone may raise the e-stop (/agree/estop); only the operator may release it
       (/agree/estop_release).
     - /agree/mode: the player, and the recorder, which puts the device in transparent mode for
       the assessment and the therapist's teaching, and back in hold after; no one else.
     - /agree/patient_profile: the scheduler (the profile in force), the recorder (the one its
       assessment measured) and the operator (a re-assessment).
     - The live view (agree_view) reads the topics it shows and every node's parameters, may raise
       the e-stop and set the player's parameters, nothing else.
     - Every ROS 2 node writes /rosout, /diagnostics and /parameter_events, may read /clock, and serves
       rclcpp's parameter services and rcl's ~/get_type_description.
     - The managed device, recorder and player serve rclcpp_lifecycle's services and write
       ~/transition_event; only the lifecycle manager and the operator may change their states.
     agree_security generate_artifacts -k KEYSTORE -p config/therapy_session.policy.xml -->
<policy version="0.2.0">
  <enclaves>
    <!-- the device: only it publishes the arm's state -->
    <enclave path="/agree/exo_sim">
      <profiles>
        <profile ns="/" node="agree_exo_sim">
          <topics publish="ALLOW">
            <topic>/joint_states</topic>
            <topic>/agree/status</topic>
            <topic>/agree/assessment/prompt</topic>
            <topic>/agree/estop</topic>
            <topic>/rosout</topic>
            <topic>/diagnostics</topic>
            <topic>~/transition_event</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>/agree/mode</topic>
            <topic>/agree/impedance_command</topic>
            <topic>/agree/estop</topic>
            <topic>/agree/estop_release</topic>
            <topic>/agree/sim/demonstrate</topic>
            <topic>/agree/sim/assess</topic>
          </topics>
          <!-- rclcpp's parameter services, rcl's type descriptions, rclcpp_lifecycle's services -->
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
            <service>~/change_state</service>
            <service>~/get_state</service>
            <service>~/get_available_states</service>
            <service>~/get_available_transitions</service>
            <service>~/get_transition_graph</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- the assessment, teaching and the session's bag; it switches the device to transparent mode while the patient is assessed and the therapist teaches -->
    <enclave path="/agree/recorder">
      <profiles>
        <profile ns="/" node="agree_recorder">
          <topics publish="ALLOW">
            <topic>/agree/demonstrations</topic>
            <topic>/agree/mode</topic>
            <topic>/agree/sim/demonstrate</topic>
            <topic>/agree/sim/assess</topic>
            <topic>/agree/patient_profile</topic>
            <topic>/agree/estop</topic>
            <topic>/rosout</topic>
            <topic>/diagnostics</topic>
            <topic>~/transition_event</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>/agree/recorder/marker</topic>
            <topic>/joint_states</topic>
            <topic>/agree/status</topic>
            <topic>/agree/mode</topic>
            <topic>/agree/impedance_command</topic>
            <topic>/agree/estop</topic>
            <topic>/agree/estop_release</topic>
            <topic>/agree/learned_trajectory</topic>
            <topic>/agree/patient_profile</topic>
            <topic>/agree/exercise_target</topic>
            <topic>/agree/planned_trajectory</topic>
            <topic>/agree/session/approved_trajectory</topic>
            <topic>/agree/exercise_outcome</topic>
            <topic>/agree/sim/demonstrate</topic>
            <topic>/agree/assessment/prompt</topic>
            <topic>/agree/sim/assess</topic>
            <topic>/agree/demonstrations</topic>
            <topic>/robot_description</topic>
            <topic>/tf</topic>
            <topic>/tf_static</topic>
            <topic>/agree/markers</topic>
            <topic>/diagnostics</topic>
          </topics>
          <!-- rclcpp's parameter services, rcl's type descriptions, rclcpp_lifecycle's services -->
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
            <service>~/change_state</service>
            <service>~/get_state</service>
            <service>~/get_available_states</service>
            <service>~/get_available_transitions</service>
            <service>~/get_transition_graph</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- learns the demonstrations -->
    <enclave path="/agree/hmm_learner">
      <profiles>
        <profile ns="/" node="agree_hmm_learner">
          <topics publish="ALLOW">
            <topic>/agree/learned_trajectory</topic>
            <topic>/agree/estop</topic>
            <topic>/rosout</topic>
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>/agree/demonstrations</topic>
          </topics>
          <!-- rclcpp's parameter services, rcl's type descriptions -->
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- the patient's ladder -->
    <enclave path="/agree/rl_scheduler">
      <profiles>
        <profile ns="/" node="agree_rl_scheduler">
          <topics publish="ALLOW">
            <topic>/agree/exercise_target</topic>
            <topic>/agree/patient_profile</topic>
            <topic>/agree/planned_trajectory</topic>
            <topic>/agree/estop</topic>
            <topic>/rosout</topic>
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>/agree/exercise_outcome</topic>
            <topic>/agree/patient_profile</topic>
          </topics>
          <!-- rclcpp's parameter services, rcl's type descriptions -->
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- the only commander of the arm -->
    <enclave path="/agree/impedance_player">
      <profiles>
        <profile ns="/" node="agree_impedance_player">
          <topics publish="ALLOW">
            <topic>/agree/impedance_command</topic>
            <topic>/agree/mode</topic>
            <topic>/agree/exercise_outcome</topic>
            <topic>/agree/estop</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
            <topic>~/transition_event</topic>
            <topic>/diagnostics</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>/joint_states</topic>
            <topic>/agree/status</topic>
            <topic>/agree/learned_trajectory</topic>
            <topic>/agree/patient_profile</topic>
            <topic>/agree/exercise_target</topic>
            <topic>/agree/planned_trajectory</topic>
            <topic>/agree/session/approved_trajectory</topic>
          </topics>
          <!-- FollowJointTrajectory, as joint_trajectory_controller offers it -->
          <actions execute="ALLOW">
            <action>~/follow_joint_trajectory</action>
          </actions>
          <!-- rclcpp's parameter services, rcl's type descriptions, rclcpp_lifecycle's services -->
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
            <service>~/change_state</service>
            <service>~/get_state</service>
            <service>~/get_available_states</service>
            <service>~/get_available_transitions</service>
            <service>~/get_transition_graph</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- agree_launch's lifecycle manager: brings the managed device, recorder and player up, nothing else -->
    <enclave path="/agree/lifecycle_manager">
      <profiles>
        <profile ns="/" node="lifecycle_manager">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/get_type_description</service>
          </services>
          <services request="ALLOW">
            <service>/agree_exo_sim/change_state</service>
            <service>/agree_recorder/change_state</service>
            <service>/agree_impedance_player/change_state</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- the arm for RViz and Foxglove: reads the device, writes only the model, TF and markers -->
    <enclave path="/agree/state_publisher">
      <profiles>
        <profile ns="/" node="agree_state_publisher">
          <topics publish="ALLOW">
            <topic>/robot_description</topic>
            <topic>/tf</topic>
            <topic>/tf_static</topic>
            <topic>/agree/markers</topic>
            <topic>/rosout</topic>
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>/joint_states</topic>
            <topic>/agree/exercise_target</topic>
            <topic>/agree/planned_trajectory</topic>
          </topics>
          <!-- rclcpp's parameter services, rcl's type descriptions -->
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- approves each planned exercise and watches every command -->
    <!-- The live view (agree_view): reads what it shows; of the session's topics it may publish
         only the e-stop. -->
    <enclave path="/agree/view">
      <profiles>
        <profile ns="/" node="agree_view">
          <topics publish="ALLOW">
            <!-- The e-stop, as every node may raise it (a Foxglove service of the view). -->
            <topic>/agree/estop</topic>
            <topic>/rosout</topic>
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>/joint_states</topic>
            <topic>/tf</topic>
            <topic>/tf_static</topic>
            <topic>/robot_description</topic>
            <topic>/agree/markers</topic>
            <topic>/agree/status</topic>
            <topic>/agree/patient_profile</topic>
            <topic>/agree/exercise_target</topic>
            <topic>/agree/planned_trajectory</topic>
            <topic>/agree/exercise_outcome</topic>
            <topic>/diagnostics</topic>
            <topic>/rosout</topic>
            <!-- what changed, for the parameter panel -->
            <topic>/parameter_events</topic>
          </topics>
          <!-- Foxglove's parameter panel reads every node's parameters and sets only the
               player's, the one node with parameters that may change during a session. -->
          <services request="ALLOW">
            <service>/agree_exo_sim/list_parameters</service>
            <service>/agree_exo_sim/get_parameters</service>
            <service>/agree_recorder/list_parameters</service>
            <service>/agree_recorder/get_parameters</service>
            <service>/agree_hmm_learner/list_parameters</service>
            <service>/agree_hmm_learner/get_parameters</service>
            <service>/agree_rl_scheduler/list_parameters</service>
            <service>/agree_rl_scheduler/get_parameters</service>
            <service>/agree_impedance_player/list_parameters</service>
            <service>/agree_impedance_player/get_parameters</service>
            <service>/agree_state_publisher/list_parameters</service>
            <service>/agree_state_publisher/get_parameters</service>
            <service>/therapy_session/list_parameters</service>
            <service>/therapy_session/get_parameters</service>
            <service>/agree_impedance_player/set_parameters</service>
          </services>
          <!-- rclcpp's parameter services, rcl's type descriptions -->
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>

    <enclave path="/agree/session">
      <profiles>
        <profile ns="/" node="therapy_session">
          <topics publish="ALLOW">
            <topic>/agree/session/approved_trajectory</topic>
            <topic>/agree/estop</topic>
            <topic>/rosout</topic>
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>/agree/demonstrations</topic>
            <topic>/agree/learned_trajectory</topic>
            <topic>/agree/exercise_target</topic>
            <topic>/agree/planned_trajectory</topic>
            <topic>/agree/exercise_outcome</topic>
            <topic>/agree/patient_profile</topic>
            <topic>/agree/impedance_command</topic>
            <topic>/agree/status</topic>
            <topic>/diagnostics</topic>
          </topics>
          <!-- rclcpp's parameter services, rcl's type descriptions -->
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <!-- the clinician's console (agree_topic, a ROS 2 CLI): may release the e-stop, re-assess the patient (or ask the simulator's patient for an assessment), mark repetitions and watch everything, but not move the arm -->
    <enclave path="/agree/operator">
      <profiles>
        <profile ns="/" node="operator">
          <topics publish="ALLOW">
            <topic>/agree/estop_release</topic>
            <topic>/agree/patient_profile</topic>
            <topic>/agree/recorder/marker</topic>
            <topic>/agree/sim/demonstrate</topic>
            <topic>/agree/sim/assess</topic>
            <topic>/agree/estop</topic>
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/clock</topic>
            <topic>/joint_states</topic>
            <topic>/agree/status</topic>
            <topic>/agree/mode</topic>
            <topic>/agree/impedance_command</topic>
            <topic>/agree/estop</topic>
            <topic>/agree/estop_release</topic>
            <topic>/agree/demonstrations</topic>
            <topic>/agree/learned_trajectory</topic>
            <topic>/agree/patient_profile</topic>
            <topic>/agree/exercise_target</topic>
            <topic>/agree/planned_trajectory</topic>
            <topic>/agree/session/approved_trajectory</topic>
            <topic>/agree/exercise_outcome</topic>
            <topic>/agree/assessment/prompt</topic>
            <topic>/agree_exo_sim/transition_event</topic>
            <topic>/agree_recorder/transition_event</topic>
            <topic>/agree_impedance_player/transition_event</topic>
            <topic>/diagnostics</topic>
          </topics>
          <!-- rcl's type descriptions -->
          <services reply="ALLOW">
            <service>~/get_type_description</service>
          </services>
          <!-- the managed nodes' lifecycles, as `ros2 lifecycle` and a lifecycle manager call them -->
          <services request="ALLOW">
            <service>/agree_exo_sim/change_state</service>
            <service>/agree_exo_sim/get_state</service>
            <service>/agree_exo_sim/get_available_states</service>
            <service>/agree_exo_sim/get_available_transitions</service>
            <service>/agree_exo_sim/get_transition_graph</service>
            <service>/agree_recorder/change_state</service>
            <service>/agree_recorder/get_state</service>
            <service>/agree_recorder/get_available_states</service>
            <service>/agree_recorder/get_available_transitions</service>
            <service>/agree_recorder/get_transition_graph</service>
            <service>/agree_impedance_player/change_state</service>
            <service>/agree_impedance_player/get_state</service>
            <service>/agree_impedance_player/get_available_states</service>
            <service>/agree_impedance_player/get_available_transitions</service>
            <service>/agree_impedance_player/get_transition_graph</service>
          </services>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
