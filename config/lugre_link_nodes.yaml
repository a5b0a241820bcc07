# Node parameters of Example 4.3 (Sec. 4.5, the LuGre link) over ROS: plant = (4.50)-(4.52) behind the generic simulated
# driver (ζ = [s, ṡ] as one joint "link"; the bristle state z unmeasured),
# estimator = Θ̂ (4.37), Ẑ (4.38) advanced with the sample held, controller = u of (4.36) tracking s_d (4.54)-(4.55).
# No observer node (the observer (4.38) is part of the estimator).
/**:
  ros__parameters:
    scenario: lugre-link
    config_file: ""
plant:
  ros__parameters:
    rate_hz: 0.0                # 0 = 1 / sim.dt = 500 Hz
    command_hold_s: 0.02
    command_ramp_s: 0.05
    restart_ramp_s: 0.1
    command_max_age_s: 0.02
    command_publishers: 1
    refuse_multiple_publishers: true
    lockstep_timeout_s: 0.5
    duration_s: 0.0
    publish_truth: true
    start_nodes: [estimator, controller]  # start once these are up with all their inputs
    start_delay_s: 0.3
    startup_timeout_s: 10.0
estimator:
  ros__parameters:
    method: ""                  # '' = the runtime's only estimator (adaptive)
controller:
  ros__parameters:
    max_pending: 50
recorder:
  ros__parameters:
    bag_dir: bags
    bag_name: ""
    chunk_flush_s: 0.1
    chunk_bytes: 262144
