# Parameters of the delta_driver node (aliquot_delta_driver). Run:
#   delta_driver --ros-args -r __ns:=/aliquot --params-file config/delta_driver.yaml
# Units are in the names (_s, _hz, _rad, _m_s). The Modbus link itself (addresses, baud rate, timeouts) is
# config/delta_modbus.yaml; the overrides below (transport, serial_port, tcp_*) win when set.
/**/delta_driver:
  ros__parameters:
    backend: "sim"                          # modbus (real controller or delta_emulator) | sim (in-process arm model)
    autostart: false                        # configure and activate at start
    cell_config: ""                         # cell.yaml path ('' = the checkout's config/cell.yaml)
    register_map: ""                        # delta_modbus.yaml path ('' = the checkout's config/delta_modbus.yaml)
    zones_dir: "build/zones"                # zones artifact directory (relative paths from the checkout root)
    transport: ""                           # override the map's link.transport: rtu | tcp
    serial_port: ""                         # override the map's link.serial_port
    baudrate: 0                             # override the map's link.baudrate (0 = the map's)
    tcp_host: ""                            # override the map's link.host
    tcp_port: 0                             # override the map's link.tcp_port (0 = the map's)
    unit_id: 0                              # override the map's link.unit_id, 1..247 (0 = the map's)
    # This file runs the EMULATED cell: delta_modbus.yaml's addresses are placeholders that only the device
    # emulator speaks, so they are accepted here. config/hardware/delta_driver.yaml (the real cell) sets false:
    # a modbus backend then refuses to configure until every address comes from the GSK manual.
    accept_placeholder_register_map: true
    stream_rate_hz: 100.0                   # setpoint streaming and control-loop rate [Hz]
    read_every: 2                           # read the arm's state every n-th control tick (state rate = stream_rate_hz / n)
    state_rate_hz: 50.0                     # joint_states publish rate, lease checks [Hz]
    status_period_s: 0.02                   # status republish period (also published on every change) [s]
    diagnostics_period_s: 0.5               # /diagnostics publish period [s]
    max_joint_speed_rad_s: 3.0              # joint speed limit between trajectory points [rad/s]
    max_start_jump_rad: 0.05                # largest allowed distance of the first point from the measured position [rad]
    start_tolerance_rad: 0.01               # a point at t = 0 stands for the measured position: this close to it [rad]
    max_stamp_age_s: 1.0                    # commands with an older header.stamp are stale [s]
    max_stamp_future_s: 0.5                 # commands stamped further ahead are refused [s]
    allow_unstamped: false                  # header.stamp 0 is refused (its age cannot be judged) unless true
    max_lease_s: 10.0                       # longest control lease a commander may claim [s]
    max_points: 20000                       # largest trajectory
    max_duration_s: 120.0                   # longest trajectory [s]
    heartbeat_timeout_s: 0.5                # device heartbeat unchanged this long = FAULT [s]
    separation_hold_s: 1.0                  # interaction: a setpoint refused only for the AUBO state's age waits
                                            # this long for a newer state, then the motion aborts [s]
    settle_timeout_s: 2.0                   # time to reach the goal after the last setpoint [s]
    goal_tolerance_rad: 0.002               # goal reached when every joint is this close [rad]
    cartesian_speed_m_s: 0.25               # tool-tip speed of delta/cartesian_target motions [m/s]
    reconnect_backoff_min_s: 0.1            # first reconnect delay after a lost link [s]
    reconnect_backoff_max_s: 2.0            # reconnect delay bound [s]
    link_timeout_s: 0.0                     # override the map's link.timeout_s (0 = the map's) [s]
    link_retries: -1                        # override the map's link.retries (-1 = the map's)
    sim_record: ""                          # sim backend: JSON-lines record of every setpoint ('' = none)
    sim_initial_theta_rad: [0.0]            # sim backend: power-on joint angles (3 values; one value = the map's)
    # sim backend's arm model: kinematic (ideal limited servos) | dynamic (aliquot_planner.dynamics: PID loops,
    # 10 W drives, rigid body; measured joints lag the setpoints, see the tracking_* values in /diagnostics).
    # With dynamic: streamed motions (this driver) are fine with the map's 4 rad/s, 40 rad/s^2; for big setpoint
    # jumps use sim_max_accel_rad_s2 <= 2.0 (from 3 rad/s^2 up the drives saturate and lag by 15-200 mrad).
    arm_model: "kinematic"
    sim_max_speed_rad_s: 0.0                # sim backend: servo profile speed limit (0 = the map's device.max_speed_rad_s) [rad/s]
    sim_max_accel_rad_s2: 0.0               # sim backend: servo profile accel limit (0 = the map's device.max_accel_rad_s2) [rad/s^2]
