"""Parameters of the contact_monitor node (contacts between the robots' links)."""
from aliquot_planner.paramschema import Param, Schema

SCHEMA = Schema("contact_monitor", (
    Param("cell_config", "", "cell.yaml path ('' = the checkout's config/cell.yaml)"),
    Param("zones_dir", "build/zones", "zones artifact: the AUBO base O from zones.json (placement_O_m)"),
    Param("aubo_base_m", [-0.25, 0.0, -1.13], "AUBO base O in `cell`, used only when zones.json is absent", "m",
          -10.0, 10.0, length=(3,)),
    Param("publish_period_s", 0.5, "monitor/contacts and /diagnostics period", "s", 0.01, 60.0),
    Param("max_pair_gap_s", 0.1, "a robot is interpolated between two samples at most this far apart (wider: the "
          "instant is uncovered, a monitor fault)", "s", 0.001, 10.0),
    Param("max_input_age_s", 0.5, "a robot's newest joint state older than this is stale input (ERROR on "
          "/diagnostics)", "s", 0.01, 60.0),
    Param("default_carrying", "none", "what the AUBO carries before the first Scenario", choices=("none", "tube", "rack")),
    Param("stop_repeat_period_s", 1.0, "a ProtectiveStop is published again this often while a breach lasts", "s",
          0.01, 60.0),
    Param("input_queue_depth", 500, "joint-state queue of the monitor's own subscriptions (a busy monitor takes "
          "samples late rather than losing them)", "", 10, 100000),
), summary="Measures the clearance between the robots' links (payload included) by stamp pairing, and stops "
   "both robots (ProtectiveStop) when it falls below safety.min_separation_m.")
