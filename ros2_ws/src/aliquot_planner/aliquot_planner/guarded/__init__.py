"""The guarded-driver framework shared by the delta and the AUBO drivers.

Pure parts (no ROS import): `validation` (any number of joints), `clock` (stamp ages on a clock that does not
jump), `control` (the single point of control: one lease holder), `core` (gate -> validation -> zone guard ->
start, arming, fault latch, scenario handling, status, outcomes). ROS shells: `node` (the lifecycle node every
driver subclasses) and `client` (the helper a commander uses to claim, renew and release control).
Each driver keeps only its backend, emulator and kinematic specifics.
"""
