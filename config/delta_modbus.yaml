# Modbus register map of the GSK C4-1100 delta controller: SITE CONFIGURATION, not code.
# Nothing public documents GSK's registers (docs/bringup.md). EVERY ADDRESS BELOW IS A
# PLACEHOLDER (placeholder: true) chosen for the emulator; replace them from the lab's GSK manual and set
# placeholder: false point by point. The driver (aliquot_delta_driver.modbus_backend) and the device
# emulator (delta_emulator) both load this file, so they cannot drift apart.
#
# Point fields: table (holding|input), address (protocol address after address_base), type
# (bool|u16|i16|u32|i32|f32; bool may name a `bit` of a u16 word), word_order (big|little, for 32-bit types),
# scale (engineering value = raw * scale + offset), offset, unit, access (r|w|rw), placeholder.
# coil/discrete tables are part of the schema but this driver does not use them (refused at load).

link:
  transport: rtu            # rtu | tcp (the node's backend parameters may override port/host)
  # RTU (RS-485 through a USB adapter on the lab PC)
  serial_port: /dev/ttyUSB0 # placeholder device path
  baudrate: 115200
  parity: N                 # N | E | O
  stopbits: 1
  bytesize: 8
  # TCP (a Modbus-TCP gateway in front of the controller)
  host: 192.168.1.50        # placeholder
  tcp_port: 502
  unit_id: 1                # station address, 1..247
  timeout_s: 0.1            # per request; one cycle at 100 Hz is 10 ms
  retries: 1                # pymodbus retries after a timeout (then the driver faults)
  inter_request_delay_s: 0.0  # RS-485 turnaround pause between requests
  max_registers_per_read: 60
  address_base: 0           # 0: addresses are protocol addresses; 1: manual-style 1-based numbers

points:
  # --- commands (holding registers, written by the driver) ---
  servo_enable:    {table: holding, address: 0,  type: u16, access: rw, unit: "1", placeholder: true}   # 1 = servo on, 0 = off
  alarm_reset:     {table: holding, address: 1,  type: u16, access: w,  unit: "1", placeholder: true}   # write 1: clear alarm (self-clearing)
  quick_stop:      {table: holding, address: 2,  type: u16, access: w,  unit: "1", placeholder: true}   # write 1: stop now, hold position
  target_theta1:   {table: holding, address: 10, type: i32, word_order: big, scale: 1.0e-6, unit: rad, access: rw, placeholder: true}
  target_theta2:   {table: holding, address: 12, type: i32, word_order: big, scale: 1.0e-6, unit: rad, access: rw, placeholder: true}
  target_theta3:   {table: holding, address: 14, type: i32, word_order: big, scale: 1.0e-6, unit: rad, access: rw, placeholder: true}
  setpoint_seq:    {table: holding, address: 16, type: u16, access: rw, unit: "1", placeholder: true}   # start: a new value = go to the targets
  heartbeat:       {table: holding, address: 17, type: u16, access: rw, unit: "1", placeholder: true}   # driver counter; device watchdog
  # --- state (input registers, read by the driver) ---
  status_ready:        {table: input, address: 0, type: bool, bit: 0, access: r, placeholder: true}
  status_enabled:      {table: input, address: 0, type: bool, bit: 1, access: r, placeholder: true}
  status_moving:       {table: input, address: 0, type: bool, bit: 2, access: r, placeholder: true}
  status_in_position:  {table: input, address: 0, type: bool, bit: 3, access: r, placeholder: true}
  status_alarm:        {table: input, address: 0, type: bool, bit: 4, access: r, placeholder: true}
  alarm_code:      {table: input, address: 1, type: u16, access: r, unit: "1", placeholder: true}
  actual_theta1:   {table: input, address: 2, type: i32, word_order: big, scale: 1.0e-6, unit: rad, access: r, placeholder: true}
  actual_theta2:   {table: input, address: 4, type: i32, word_order: big, scale: 1.0e-6, unit: rad, access: r, placeholder: true}
  actual_theta3:   {table: input, address: 6, type: i32, word_order: big, scale: 1.0e-6, unit: rad, access: r, placeholder: true}
  setpoint_seq_ack: {table: input, address: 8, type: u16, access: r, unit: "1", placeholder: true}  # last accepted setpoint_seq
  device_heartbeat: {table: input, address: 9, type: u16, access: r, unit: "1", placeholder: true}  # device counter (driver watchdog)

# The roles the driver binds to, each naming a point above.
roles:
  enable: servo_enable
  alarm_reset: alarm_reset
  stop: quick_stop
  targets: [target_theta1, target_theta2, target_theta3]
  start: setpoint_seq
  heartbeat: heartbeat
  status_ready: status_ready
  status_enabled: status_enabled
  status_moving: status_moving
  status_in_position: status_in_position
  status_alarm: status_alarm
  alarm_code: alarm_code
  actuals: [actual_theta1, actual_theta2, actual_theta3]
  start_ack: setpoint_seq_ack
  device_heartbeat: device_heartbeat

# Alarm codes of alarm_code (placeholders; the emulator raises these).
alarm_codes:
  1: setpoint outside the joint limits
  2: driver heartbeat lost (device watchdog)
  3: servo fault (injected)
  4: following error

# The emulated device's servo parameters (used by delta_emulator and the sim backend only). The joint
# limits default to cell.yaml delta.joint_min_rad/joint_max_rad (null); numbers here must equal them.
device:
  joint_min_rad: null
  joint_max_rad: null
  max_speed_rad_s: 4.0
  max_accel_rad_s2: 40.0
  watchdog_s: 0.5           # servo off + alarm 2 when the driver heartbeat does not change for this long
  tick_hz: 500              # servo model update rate
  # Power-on pose: initial_theta_rad, or (when null) the IK of initial_platform_m with cell.yaml's geometry.
  # The default is the paper's home P_h (0, 0, -570 mm) as the zone build places it (zones.json home_m).
  initial_theta_rad: null
  initial_platform_m: [0.0, 0.0, -0.575]
