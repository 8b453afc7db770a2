# The REAL AUBO-i5 over ARCS JSON-RPC: overlaid on config/aubo_driver.yaml by real_cell.launch.py and read
# by `aliquot preflight`. The login is never in a file: export the two environment variables named below in
# the shell that starts the driver (e.g. from the lab's secret store), then run `aliquot preflight`.
/**/aubo_driver:
  ros__parameters:
    backend: arcs                  # our JSON-RPC client (pyaubo_sdk: AUBO's own SDK, where installed)
    host: 192.168.1.10             # the controller's address on the lab network (placeholder: set it)
    port: 30004                    # ARCS JSON-RPC over TCP
    framing: sof                   # what the official SDK sends; needed for the login
    login: true                    # send the SDK's login frame with the credentials below
    user_env: AUBO_USER            # name of the environment variable holding the user name
    secret_env: AUBO_PASSWORD      # name of the environment variable holding the login secret (token)
    autostart: false               # configure and activate by hand (lifecycle), after the preflight
