# Contact monitor node (aliquot_planner/nodes/contact_monitor.py): the clearance between the two robots' link
# spherocylinders (cell.yaml link_radius_m), the AUBO's payload included (cell.yaml aubo.payload), from their
# joint states paired by header stamp; below cell.yaml safety.min_separation_m it publishes a protective stop.
# `aliquot bag report` reads the pairing keys from here too, so the offline figure is the monitor's. SI units.
/**:
  ros__parameters:
    cell_config: ""               # "" = config/cell.yaml of the checkout
    zones_dir: "build/zones"      # the AUBO base O from zones.json (placement_O_m)
    aubo_base_m: [-0.25, 0.0, -1.13]   # only when zones.json is absent (the paper's O)
    publish_period_s: 0.5         # monitor/contacts and /diagnostics period [s]
    # Pairing: each robot's joints are interpolated linearly between its two samples bracketing an instant, if
    # they are at most this far apart [s]; wider gaps leave the instants uncovered (a monitor fault). Linear
    # interpolation errs by at most a*dt^2/8: 12 rad/s^2 (the AUBO's limit in the demo) over 0.1 s is 15 mrad,
    # ~12 mm at 0.8 m of reach; the drivers publish every 20 ms (delta) and 50 ms (AUBO), where it is 1-4 mm.
    max_pair_gap_s: 0.1
    max_input_age_s: 0.5          # a robot's newest joint state older than this [s] = stale input: a fault
    default_carrying: "none"      # what the AUBO holds before the first Scenario (none = its gripper alone)
    stop_repeat_period_s: 1.0     # the protective stop is published again this often while the breach lasts [s]
    input_queue_depth: 500        # joint states queued per robot while the monitor is behind (~7 s of both)
