# Sequencer node (aliquot_planner/nodes/sequencer.py) and the cycle model it shares with `aliquot experiments`
# (aliquot_planner/cell). SI units; each key names its unit. The delta's speeds, the tube's a and v1,
# dispensing and tip work are NOT here: they are cell.yaml `timing:` (the coordinator's predictor reads them too).
sequencer:
  ros__parameters:
    cell_config: ""               # "" = config/cell.yaml of the checkout
    zones_dir: "build/zones"      # ZoneGuard artifact: scenario switches are checked against it
    strategy: "photo"             # photo | stop | photo_motion | motion (Table 2's four strategies)
    delay_s: 0.0                  # the experiments' delta delay t0: tip released this long after the photograph
    cycles: 1                     # tubes per start
    time_scale: 1.0               # the cycle this many times faster (demo); the coordinator must use the same
    autostart: false              # start the cycle as soon as both drivers report IDLE
    sample_dt_s: 0.05             # trajectory point spacing [s]
    motion_timeout_margin_s: 5.0  # a motion not finished this long after its planned end aborts the cycle
    event_timeout_s: 20.0         # photograph / plan not received within this time aborts the cycle
    speed_profile: ""             # cell.yaml timing profile: section6 | lab; "" = cell.yaml's timing.profile (the
                                  # coordinator reads the same cell.yaml: give both the same profile)

    # --- the cycle (shared with the DES) ---
    delta_fast_accel_mps2: 2.0    # ramps of the fast moves (0 = constant speed v0, the paper's Eq. 31): the
                                  # arm's joints are acceleration-limited, a speed step makes it lag and settle
    delta_immersion_m: 0.003      # the tip starts the slow descent this far below the liquid surface
    delta_home_tip_m: [0.0, 0.0, -0.72]   # tip at the home position P_h (0, 0, -0.57) m + the 0.15 m tool
    delta_home_speed_mps: 0.05    # to and from P_h (top of the workspace: large joint rates per m/s)
    delta_return_home: true       # end a run with the delta at P_h (scenario home); a run starts at the new tips
    # The free limits: the empty gripper only. Every move with a tube in the gripper (filled, or spent and still
    # wet) runs under the tube limits of cell.yaml timing (tube_speed_mps, tube_accel_mps2: Section 6.2) with the
    # tube upright (Eq. 17). Section 6 gives no free speed of the AUBO: ASSUMED, a tenth of the AUBO-i5
    # datasheet's 2.8 m/s tool speed; the lab profile (cell.yaml timing.profiles.lab) sets its own.
    aubo_free_speed_mps: 0.25     # the AUBO's flange-held tool point on free moves (empty gripper)
    aubo_free_accel_mps2: 0.50    # ASSUMED (no datasheet figure)
    aubo_rack_lift_m: 0.10        # approach height above a rack position
    aubo_rack_speed_mps: 0.10     # into and out of a rack
    aubo_grip_s: 0.3
    aubo_release_s: 0.3
    aubo_photo_turn_rad: 0.075    # the tube is turned by +-4.3 deg about its axis for the camera (0.3 s)
    aubo_photo_turn_speed_radps: 1.0
    aubo_base_m: [-0.25, 0.0, -1.13]   # AUBO base O (Section 5); zones.json's placement wins when present
    # the tube's length and the gripper's offsets come from config/cell.yaml aubo.payload (one place)
    # Grip turns [rad]: the flange normal (flange -> tube) points radially from the AUBO base axis, turned by
    # these about the tube axis at each site; routes turn linearly between them.
    grip_turn_line_rad: -0.3      # least link clearance to the delta along the line: 23 mm (plan check)
    grip_turn_new_rack_rad: 0.0
    grip_turn_spent_rack_rad: 0.0
    handshake_s: 0.0              # DES only: time for a waiting robot to hear the other's status [real s]
    motion_latency_s: 0.10        # DES only: a motion is reported finished this long after its planned end
    command_lead_s: 0.4           # both robots' parts of a meeting in motion are sent this far ahead, stamped
                                  # with their common start, and both drivers start them then [real s]
                                  # (planning, DDS and the delta driver's checks took 0.15-0.25 s; the delta
                                  # driver refuses stamps more than its max_stamp_future_s 0.5 s ahead)
                                  # [real s]; measured in the emulated cell: +0.09..0.14 s per delta motion
                                  # (driver validation + ZoneGuard before the start, servo settle at the end)
    dosing_waits_for_aubo: false
    aubo_leaves_after_delta: true # the AUBO takes the spent tube off the line once the delta reached the small
                                  # tubes (leaving together, the tool passed the held tube's mouth 3 mm apart)
    # false: the cycle runs in `interaction` where it would switch to `dosing`. With the dosing zone the drivers
    # now enforce (the delta's work at the layout's sites, zones/dosing_work.py), no layout of ours passes the
    # offline plan check in `dosing` yet: the AUBO's rack-to-rack swing through the front of its base and its
    # elbow-up reach into the racks cross the delta's rods (chain 3 hangs over the AUBO's side) by 17-110 mm
    # (zones/README.md, "Dosing scenario"). true once a layout passes tests/test_cell_plan.py with it.
    use_dosing_scenario: false
