# Node parameters of Example 4.2 (Sec. 4.5) over ROS: plant = (4.49) behind the generic simulated
# driver (the measured state x as one joint "x": position x[0], velocity x[1]; z unmeasured),
# estimator = Θ̂ (4.37), Ẑ (4.38) advanced with the sample held, controller = u of (4.36).
# No observer node (the observer (4.38) is part of the estimator).
/**:
  ros__parameters:
    scenario: example-4-2
    config_file: ""
plant:
  ros__parameters:
    rate_hz: 0.0                # 0 = 1 / sim.dt = 200 Hz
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
