# Node parameters of the flexible-link scenario (Example 2.1): plant = the model (2.59)
# behind the generic simulated driver (y = [theta_m, omega_m] as one joint "motor"),
# observer = (2.50), controller = u = -K x_hat (2.37). No estimator node.
/**:
  ros__parameters:
    scenario: flexible-link
    config_file: ""
plant:
  ros__parameters:
    rate_hz: 0.0                # 0 = 1 / sim.dt = 1 kHz
    command_hold_s: 0.02        # see megatorque_nodes.yaml
    command_ramp_s: 0.05
    restart_ramp_s: 0.1
    command_max_age_s: 0.02
    command_publishers: 1
    refuse_multiple_publishers: true
    lockstep_timeout_s: 0.5
    duration_s: 0.0
    publish_truth: true
    start_nodes: [observer, controller]  # start once these are up with all their inputs
    start_delay_s: 0.3
    startup_timeout_s: 10.0
    wait_for_manager: false     # true: stay unconfigured until a lifecycle manager calls /plant/change_state
observer:
  ros__parameters:
    stale_after_s: 0.1          # real time: drop joint states older than this [s]
controller:
  ros__parameters:
    max_pending: 50
recorder:
  ros__parameters:
    bag_dir: bags
    bag_name: ""
    chunk_flush_s: 0.1          # close + flush the open MCAP chunk at this age: a SIGKILL loses <= ~0.15 s
    chunk_bytes: 262144         # ... or at this size
