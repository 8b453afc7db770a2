# operator_panel node (aliquot_planner/nodes/operator_panel.py): the cell's web page on localhost.
operator_panel:
  ros__parameters:
    host: "127.0.0.1"                 # serve on this address only (loopback: the cell's own screen)
    port: 8080                        # TCP port (0 = any free one; the log says which)
    allow_remote: false               # true to serve a non-loopback host: the panel has no login, anyone who
                                      # reaches it can press its buttons
    push_period_s: 0.1                # at most one page update per this [s]
    service_timeout_s: 5.0            # a button's service call gives up after this [s]
    cell_config: ""                   # "" = config/cell.yaml of the checkout
    zones_dir: "build/zones"          # the zones drawn in the views, and the AUBO base O
    aubo_base_m: [-0.25, 0.0, -1.13]  # used only when zones.json is absent [m, cell]
