"""Parameters of the contact_monitor node (contacts between the robots' links)."""
from aliquot_planner.paramschema import Param, Schema

SCHEMA = Schema("contact_monitor", (
    Param("cell_config", "", "cell.yaml path ('' = the checkout's config/cell.yaml)"),
    Param("zones_dir", "build/zones", "zones artifact: the AUBO base O from zones.json (placement_O_m)"),
    Param("aubo_base_m", [-0.25, 0.0, -1.13], "AUBO base O in `cell`, used only when zones.json is absent", "m",
          -10.0, 10.0, length=(3,)),
    Param("publish_period_s", 0.5, "monitor/contacts and /diagnostics period", "s", 0.01, 60.0),
), summary="Counts contacts between the delta's and the AUBO's links from their measured joints.")
