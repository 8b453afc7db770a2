# `make demo` (python -m aliquot_planner.demo): the emulated cell end to end. SI units.
time_scale: 2.0          # the cycle runs this many times faster in the cell AND in the DES it is compared with
                         # (speeds x k, accelerations x k^2, durations / k); reported times are cell times x k
cycles_per_run: 1        # tubes per strategy and delay (runs of 1-2 min under the interaction speed cap; the e2e test runs 2)
delays_s: [2.0, 4.0]     # delta delays t0 of Table 2 (cell time)
strategies: [photo, stop] # the meetings at rest; the meetings in motion run with --strategies photo_motion motion
                          # (at x1, below) but not yet reliably: README, "Status and known gaps"
time_scale_by_strategy:  # these run at the paper's speeds: in a meeting in motion the dosing tip follows the
  photo_motion: 1.0      # moving tube inside its 5.5 mm bore, and the two robots' states tens of ms apart put
  motion: 1.0            # it up to ~4 mm off the axis at x1, past the bore at x2
seed: 0                  # tubes: the first cycles_per_run tubes of the simulated vision's seeded model,
                         # written to build/demo/tubes.yaml and replayed for every run
max_aliquots: 3          # of that model (dispensing is off the measured cycle but sets the run's length)
sequencer:               # overrides of config/sequencer.yaml (written to build/demo/sequencer.yaml)
  delta_return_home: false   # the next run starts at the new-tip site
out_dir: build/demo
run_timeout_s: 240.0     # one run (all its cycles) must finish within this [s]
startup_timeout_s: 40.0  # drivers IDLE and every node up within this [s]
agreement_pct: 5.0       # reported beside the cell-vs-DES difference (report.json des_agreement); never a failure
# Driver settings of the emulated cell (command-line overrides of config/<driver>.yaml):
aubo_driver:
  status_period_s: 0.05        # the sequencer and the vision wait on status; 0.5 s would add latency
  max_joint_speed_rad_s: 2.5   # the emulator's arm allows 3.1-3.9 rad/s
  max_joint_accel_rad_s2: 12.0 # the emulator's arm limit; each point is a rest-to-rest moveJoint
delta_driver:
  state_rate_hz: 50.0
  link_timeout_s: 0.3          # the RTU line over a pty on a loaded 2-core box: 0.1 s x 2 tries timed out
  link_retries: 2
