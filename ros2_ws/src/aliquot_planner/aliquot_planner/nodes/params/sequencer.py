"""Parameters of the sequencer node (the aliquoting cycle with both drivers).

Only the node's own parameters: the cycle model's keys in the same config/sequencer.yaml (speeds, grip
geometry, waits; aliquot_planner.cell.params.CycleParams) are read from params_file at each start.
"""
from aliquot_planner.cell.cycle import STRATEGIES as _CYCLE_STRATEGIES
from aliquot_planner.paramschema import Param, Schema

#: Table 2's four and the faster ones (the cycle model's own list).
STRATEGIES = tuple(_CYCLE_STRATEGIES)

SCHEMA = Schema("sequencer", (
    Param("cell_config", "", "cell.yaml path ('' = the checkout's config/cell.yaml)"),
    Param("zones_dir", "build/zones", "zones artifact: scenario switches are checked against it"),
    Param("params_file", "", "the cycle model's file ('' = config/sequencer.yaml), read at each start"),
    Param("strategy", "photo", "the strategy of the next run (Table 2's four, or pipeline)", choices=STRATEGIES, live=True),
    Param("delay_s", 0.0, "the experiments' delta delay t0: tip released this long after the photograph", "s",
          0.0, 600.0, live=True),
    Param("cycles", 1, "tubes per start", "", 1, 100000, live=True),
    Param("time_scale", 1.0, "the cycle this many times faster (demo); the coordinator must use the same", "",
          0.01, 100.0, live=True),
    Param("autostart", False, "start a run as soon as both drivers report IDLE"),
    Param("sample_dt_s", 0.05, "trajectory point spacing", "s", 0.001, 1.0, live=True),
    Param("motion_timeout_margin_s", 5.0, "a motion not finished this long after its planned end aborts the cycle",
          "s", 0.0, 600.0, live=True),
    Param("event_timeout_s", 20.0, "a photograph or plan not received within this aborts the cycle", "s",
          0.1, 3600.0, live=True),
    Param("scenario_timeout_s", 5.0, "both robots must be inside a new scenario's limits within this", "s", 0.1, 600.0,
          live=True),
    Param("aubo_joint_speed_rad_s", 1.0, "the AUBO driver's max_joint_speed_rad_s (its moveJoint v)", "rad/s",
          0.01, 3.2, live=True),
    Param("aubo_joint_accel_rad_s2", 3.0, "the AUBO driver's max_joint_accel_rad_s2 (its moveJoint a)", "rad/s²",
          0.01, 50.0, live=True),
    Param("aubo_max_points", 64, "the AUBO driver's max_points", "", 2, 10000, live=True),
    Param("goto_speed_rad_s", 0.4, "joint speed of the moves to the scripts' start poses", "rad/s", 0.01, 3.0,
          live=True),
    Param("speed_profile", "", "cell.yaml timing profile of the run: section6 | lab ('' = cell.yaml's timing.profile)",
          choices=("", "section6", "lab"), live=True),
    Param("results_file", "", "JSON of each run's marks and cycle times ('' = none)", live=True),
    Param("tube_prefix", "", "only photographs whose tube_id starts with this are used", live=True),
), summary="Runs the cycle of Figure 2: trajectories and scenario out, statuses, photographs and plans in. "
           "Live parameters take effect at the next start. The cycle model's keys in the same file "
           "(config/sequencer.yaml below `--- the cycle ---`) are read from params_file at each start.")
