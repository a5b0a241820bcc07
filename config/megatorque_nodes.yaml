# Node parameters of the Megatorque scenario (Sec. 5.2.3), for
#   install/lipschitz_ctl/lib/lipschitz_ctl/<node> --ros-args --params-file config/ros.yaml \
#       --params-file config/megatorque_nodes.yaml
# and for the in-process harness (lipschitz-ctl run megatorque).
/**:
  ros__parameters:
    scenario: megatorque
    config_file: ""             # "" = the installed config/megatorque.yaml
plant:
  ros__parameters:
    rate_hz: 0.0                # 0 = 1 / drive.control_period = 500 Hz
    command_hold_s: 0.02        # without a valid command: hold the last effort 20 ms (10 periods) ...
    command_ramp_s: 0.05        # ... then ramp it to zero over 50 ms (the hold's end is a watchdog trip)
    restart_ramp_s: 0.1         # after a trip, returning commands are blended in over 0.1 s (soft restart)
    command_max_age_s: 0.02     # a late command (for an earlier sample) is still applied if <= 20 ms old
    command_publishers: 1       # more publishers on /joint_commands: ERROR ...
    refuse_multiple_publishers: true  # ... and every command refused while they persist
    lockstep_timeout_s: 0.5     # lockstep: advance with the watchdog after this wall time
    duration_s: 0.0             # 0 = run until shut down
    publish_truth: true
    start_nodes: [observer, estimator, controller]  # start once these are up with all their inputs
    start_delay_s: 0.3          # ... and give the last DDS matches this long
    startup_timeout_s: 10.0
    wait_for_manager: false     # true: stay unconfigured until a lifecycle manager calls /plant/change_state
    # Drive velocity trip. The rated maximum is 3 rev/s (18.85 rad/s), but the thesis's own
    # experiment spins the elbow at "around 20 rad/s" with 4 N m (3.2 rev/s; our simulation peaks
    # at ~19 rad/s), so a trip at exactly 3 rev/s stops the Sec. 5.2.3 run after ~7 s. Decision: the
    # scenario trips at 3.5 rev/s (22 rad/s); the driver's default and the fault test use 3 rev/s.
    velocity_trip_rev_s: 3.5
observer:
  ros__parameters:
    velocity_bandwidth: 60.0    # rad/s, both corrector poles at exp(-60 * 0.002)
    use_model: true
estimator:
  ros__parameters:
    stale_after_s: 0.1          # real time: drop joint states older than this [s]
    method: adaptive            # adaptive (5.93) + (5.96) | ls (5.50)-(5.53) | gradient (5.69): identification
controller:
  ros__parameters:
    law: adaptive               # adaptive (5.79) + (5.97) | ideal (5.107) + (5.109)
    max_pending: 50
recorder:
  ros__parameters:
    bag_dir: bags
    bag_name: ""
    chunk_flush_s: 0.1          # close + flush the open MCAP chunk at this age: a SIGKILL loses <= ~0.15 s
    chunk_bytes: 262144         # ... or at this size
