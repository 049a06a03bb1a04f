# agree_topic: the command-line tool has no parameters of its own; this file exists so it takes
# --params-file / -p like every node (use_sim_time included).
/**:
  ros__parameters: {}
