"""Parameters of the coordinator node (where and when the robots meet)."""
from aliquot_planner.paramschema import Param, Schema

SCHEMA = Schema("coordinator", (
    Param("cell_config", "", "cell.yaml path ('' = the checkout's config/cell.yaml); timing and layout"),
    Param("mode", "motion", "relocation mode when the delta is late: stop (Sect. 6.2) or motion (6.3)",
          choices=("stop", "motion")),
    Param("delay_tolerance_s", 0.2, "a predicted delay up to this is no delay (below the timing noise); "
          "1e6 = never relocate (the photo strategy)", "s", 0.0, 1e6),
    Param("min_saving_s", 0.05, "a relocation saving less than this does not pay (keep the photo point)", "s",
          0.0, 60.0),
    Param("comotion", True, "mode motion: the tube keeps moving while the delta aspirates"),
    Param("saving_reference", "line", "the delta's next site when computing saved_s",
          choices=("line", "small_tubes")),
    Param("stale_after_s", 5.0, "refuse events older than this (the scene has moved on)", "s", 0.01, 3600.0),
    Param("future_tolerance_s", 0.5, "refuse events stamped further ahead than this (clock skew allowance)", "s",
          0.0, 60.0),
    Param("status_timeout_s", 2.0, "a robot status older than this is not used for the prediction", "s", 0.01, 600.0),
    Param("replan_eps_s", 0.02, "republish the plan when the meeting time moves more than this", "s", 0.0, 10.0),
    Param("replan_eps_m", 0.001, "... or the meeting point moves more than this", "m", 0.0, 1.0),
    Param("max_tubes", 64, "photographed tubes remembered (a rack or two)", "", 1, 10000),
    Param("predictor_window", 20, "recent (prediction, actual) pairs the delay predictor learns from", "", 1, 10000),
    Param("predictor_prior_weight_s2", 25.0, "weight of the predictor's prior scale 1 (about one 5 s observation)",
          "s²", 0.0, 1e6),
    Param("diagnostics_period_s", 1.0, "/diagnostics publish period", "s", 0.05, 60.0),
    Param("experiment_release_delay_s", -1.0, "experiments only: the delta is released this long after the "
          "photograph (< 0 = off: predicted from the delta's status)", "s", -1.0, 600.0),
), summary="Predicts the delta's delay and publishes the interaction point and plan.")
