# `make demo` (python -m aliquot_planner.demo): the emulated cell end to end. SI units.
time_scale: 2.0          # the cycle runs this many times faster in the cell AND in the DES it is compared with
                         # (speeds x k, accelerations x k^2, durations / k); reported times are cell times x k
cycles_per_run: 1        # tubes per strategy and delay (8 runs of ~20 s fit the 5 min; the e2e test runs 2)
delays_s: [2.0, 4.0]     # delta delays t0 of Table 2 (cell time)
strategies: [photo, stop, photo_motion, motion]
seed: 0                  # tubes: the first cycles_per_run tubes of the simulated vision's seeded model,
                         # written to build/demo/tubes.yaml and replayed for every run
max_aliquots: 3          # of that model (dispensing is off the measured cycle but sets the run's length)
sequencer:               # overrides of config/sequencer.yaml (written to build/demo/sequencer.yaml)
  delta_return_home: false   # the next run starts at the new-tip site
out_dir: build/demo
run_timeout_s: 90.0      # one run (all its cycles) must finish within this [s]
startup_timeout_s: 40.0  # drivers IDLE and every node up within this [s]
agreement_pct: 5.0       # the demo fails when a measured mean cycle differs from the DES by more
# Driver settings of the emulated cell (command-line overrides of config/<driver>.yaml):
aubo_driver:
  status_period_s: 0.05        # the sequencer and the vision wait on status; 0.5 s would add latency
  max_joint_speed_rad_s: 2.5   # the emulator's arm allows 3.1-3.9 rad/s
  max_joint_accel_rad_s2: 12.0 # the emulator's arm limit; each point is a rest-to-rest moveJoint
delta_driver:
  state_rate_hz: 50.0
  link_timeout_s: 0.3          # the RTU line over a pty on a loaded 2-core box: 0.1 s x 2 tries timed out
  link_retries: 2
# The layout the cell runs with. cell.yaml's Fig. 26 sites are inside the delta's workspace (ball-joint skew
# <= 48 deg: ~0.7 m of reach) but fail the offline plan check: their tube mouths (z = -0.92 / -0.95 m) leave the
# AUBO's wrist inside the table's cells (the layer centred at z = -1.05 m) when it reaches into a rack, and the
# robots touch. Until cell.yaml's layout is revised, the demo and the end-to-end test override it with this
# compact one (the zones hash does not cover `layout:`); with it the offline plan check finds no refusal and no
# contact for all four strategies. Remove to use cell.yaml's.
layout_override:
  # Fitted to the refined placement (O = (-249, 0, -1042) mm, table cells centred at z = -1.05 m) with the offline
  # plan check (tests/test_cell_plan.py): every site 50 mm above the table layer's reach; the racks within 0.44 m
  # of the AUBO's base (its rack-to-rack swing, an arc about the base through +x, then clears the delta's tool
  # at home); the photo point's line of interaction 0.3 m off the base in x (next to its base the AUBO finds
  # no IK); the new-tip site far enough to +x and +y that the AUBO's upper arm, reaching into the new rack,
  # passes the delta's rod 3a there (at (0.20, 0.05) it went 21 mm inside). Least gap between the robots
  # 18.5 mm (the meeting in motion, rod 3a and the AUBO's forearm).
  new_rack_m: [-0.37, 0.42, -0.87]
  spent_rack_m: [-0.37, -0.37, -0.87]
  photo_point_m: [0.067, 0.20, -0.85]
  interaction_direction: [0.0, -1.0, 0.0]
  interaction_segment_length_m: 0.40
  new_tips_m: [0.24, 0.13, -0.85]
  used_tips_m: [0.25, -0.04, -0.85]
  small_tubes_m: [0.21, -0.10, -0.85]
  delta_approach_z_m: -0.80
