"""Parameters of the operator_panel node (the cell's web page on localhost)."""
from aliquot_planner.paramschema import Param, Schema

SCHEMA = Schema("operator_panel", (
    Param("host", "127.0.0.1", "serve on this address only (loopback: the cell's own screen)"),
    Param("port", 8080, "TCP port (0 = any free one; the log says which)", "", 0, 65535),
    Param("allow_remote", False, "true to serve a non-loopback host: the panel has no login, anyone who reaches it "
          "can press its buttons"),
    Param("push_period_s", 0.1, "at most one page update per this", "s", 0.01, 10.0),
    Param("service_timeout_s", 5.0, "a button's service call gives up after this", "s", 0.1, 60.0),
    Param("cell_config", "", "cell.yaml path ('' = the checkout's config/cell.yaml)"),
    Param("zones_dir", "build/zones", "the zones drawn in the views, and the AUBO base O"),
    Param("aubo_base_m", [-0.25, 0.0, -1.13], "AUBO base O in `cell`, used only when zones.json is absent", "m",
          -10.0, 10.0, length=(3,)),
), summary="Serves the operator panel: both robots, scenario, control holder, plan, cycles, views; buttons "
   "through the cell's services.")
