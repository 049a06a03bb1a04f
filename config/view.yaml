# agree_view: documented defaults (embedded in the binary; override with --params-file or -p).
/**:
  ros__parameters:
    # The WebSocket's address. Localhost unless set: a clinic's view runs on the session's
    # computer; another address is served with a warning in the log.
    host: 127.0.0.1
    port: 8765                    # Foxglove's default; 0 takes any free port, logged (range 0..65535)
    joint_states_hz: 50.0         # /joint_states to the view at most this often, Hz (range 1..1000)
    # Messages kept per client while its WebSocket is not read; beyond, the oldest are dropped and
    # the loops never wait for a view.
    message_backlog: 1024         # (range 1..1000000)
    # The e-stop as a Foxglove service (/agree/estop, std_srvs/srv/Trigger): a call publishes true
    # on /agree/estop, as any node of the session may. Releasing it stays the operator's.
    estop_service: true
    # Foxglove's parameter panel: these nodes' parameters (fully qualified names), read through
    # their parameter services and set through ~/set_parameters, as `ros2 param set` does: the
    # node validates and answers. Empty: no panel. Under SROS2 the view's enclave decides what
    # it may read and set (config/therapy_session.policy.xml grants the player's set only).
    parameter_nodes: [/agree_exo_sim, /agree_recorder, /agree_hmm_learner, /agree_rl_scheduler,
                      /agree_impedance_player, /agree_state_publisher, /therapy_session]
    # Clients served at once; one more is answered 503 and closed (range 1..64).
    max_clients: 4
