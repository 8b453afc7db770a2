# Parameters of the aubo_driver lifecycle node (aliquot_aubo_driver). Start it with
#   aubo_driver --ros-args -r __ns:=/aliquot --params-file config/aubo_driver.yaml
# SI units; each key names its unit. Credentials are NEVER in this file: it names the environment variables.
/**/aubo_driver:
  ros__parameters:
    backend: sim                   # sim (in-process arm) | arcs (our JSON-RPC client) | pyaubo_sdk (AUBO's SDK)
    autostart: false               # true: configure + activate at start (the demo sets it)
    # --- link (arcs / pyaubo_sdk) ---
    host: 127.0.0.1                # controller address (the lab arm's IP; 127.0.0.1 for aubo_emulator)
    port: 30004                    # ARCS JSON-RPC over TCP
    framing: sof                   # sof (what the official SDK sends) | json (plain JSON objects, no login)
    rpc_timeout_s: 0.5             # per call; a timeout FAULTs the driver
    login: true                    # send the SDK's __login__ frame (sof only)
    user_env: AUBO_USER            # env var holding the user name
    secret_env: AUBO_PASSWORD      # env var holding the login secret (see README: arcs needs the SDK token)
    min_interface_version: 22000   # SystemInfo.getInterfaceVersionCode range accepted (0.22.0 ..)
    max_interface_version: 999999
    speed_fraction: 1.0            # setSpeedFraction at connect, (0, 1]
    # --- geometry and zones ---
    cell_config: config/cell.yaml  # relative paths are relative to the checkout (ALIQUOT_ROOT)
    zones_dir: build/zones         # the zones artifact; its config hash must match cell_config
    # Paper convention -> controller convention, per joint: q_ctrl = sign * q_paper + offset [rad].
    # Identity until the mapping is confirmed on the lab arm (the paper measures theta2 from the horizontal;
    # the AUBO's zero is the upright arm, which would make joint 2's offset pi/2 with its sign to be checked).
    joint_offsets_rad: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    joint_signs: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    sim_q0_rad: [-2.3562, 0.6, -0.5, 0.0, 0.0, 0.0]   # sim arm start (paper convention): arm_model.READY_Q
    # --- rates ---
    state_rate_hz: 50.0            # controller reads, joint_states, fault detection, lease checks [Hz];
                                   # cell.yaml's safety.stop_time_s.aubo counts one poll of 1/50 s
    status_period_s: 0.5           # status republish period (also published on every change) [s]
    diagnostics_period_s: 1.0      # [s]
    # --- motion and validation ---
    max_joint_speed_rad_s: 1.0     # cap on every joint's speed (also the v of moveJoint)
    max_joint_accel_rad_s2: 3.0    # a of moveJoint
    stop_accel_rad_s2: 6.0         # stopJoint deceleration
    max_points: 64                 # points per trajectory (each is one queued moveJoint)
    max_duration_s: 600.0          # longest trajectory [s]
    max_stamp_age_s: 2.0           # header.stamp older than this is stale [s]
    max_stamp_future_s: 0.5        # header.stamp later than now + this is refused [s]
    allow_unstamped: false         # header.stamp 0 is refused (its age cannot be judged) unless true
    start_tolerance_rad: 0.05      # a point at t = 0 stands for the measured joints: this close to them (per joint)
    max_start_jump_rad: 0.35       # the first point (at any time) lies within this of the measured joints
    goal_tolerance_rad: 0.01       # final error for 'succeeded'
    startup_timeout_s: 10.0        # power on + brake release on enable
    auto_startup: true             # enable powers on and releases the brakes when needed
    completion_grace_s: 0.5        # idle controller this long after sending = motion finished
    max_lease_s: 10.0              # longest control lease a commander may claim [s]
    separation_hold_s: 1.0         # interaction: a trajectory refused only for the delta state's age is
                                   # checked again on each newer state this long before it is refused [s]
