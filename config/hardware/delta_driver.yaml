# The REAL delta (GSK C4-1100 controller) over Modbus RTU: overlaid on config/delta_driver.yaml by
# real_cell.launch.py and read by `aliquot preflight`. Set these for the lab, then run `aliquot preflight`.
# Only what differs from the emulated cell is here; every other value stays in config/delta_driver.yaml.
/**/delta_driver:
  ros__parameters:
    backend: modbus                # the real controller (never sim on the real cell)
    transport: rtu                 # rtu (RS-485 via a USB adapter) | tcp (a Modbus-TCP gateway: set tcp_host/tcp_port)
    serial_port: /dev/ttyUSB0      # the adapter's tty; prefer its stable name under /dev/serial/by-id/
    baudrate: 115200               # [Bd] as set on the controller (0 = delta_modbus.yaml link.baudrate)
    unit_id: 1                     # the controller's Modbus station address, 1..247
    tcp_host: ""                   # transport tcp: the gateway's address
    tcp_port: 0                    # transport tcp: its port (0 = delta_modbus.yaml link.tcp_port, 502)
    # Refuse to configure while any register address in delta_modbus.yaml is a placeholder. Never true here.
    accept_placeholder_register_map: false
    autostart: false               # configure and activate by hand (lifecycle), after the preflight
