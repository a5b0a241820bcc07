# Parameters shared by every node of the suite (ROS 2 parameter-file form).
# Scenario-specific files (megatorque_nodes.yaml, flexible_link_nodes.yaml) come after this one.
/**:
  ros__parameters:
    mode: realtime              # realtime (wall clock) | lockstep (plant owns /clock; set use_sim_time too)
    diagnostics_period_s: 1.0   # /diagnostics period, node clock [s]
    qos_depth: 20               # history depth of the per-tick topics
    stale_after_s: 0.1          # real time: inputs older than this are dropped [s]
    future_tolerance_s: 0.05    # inputs stamped further ahead of the node clock are dropped [s] (25 periods)
    input_timeout_s: 0.5        # /diagnostics goes STALE after this long without input [s]
