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
