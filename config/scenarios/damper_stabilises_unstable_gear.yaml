# The example shimmy damper in the loop stabilises a gear that is unstable without it.
# Omega = 0.5: the linear gear is unstable above 7.85 km/h; at 10 m/s its worst mode grows at
# +9.3 1/s, and with a rate damper of 50 N m s/rad it decays at -28.7 1/s (core.stability).
name: damper_stabilises_unstable_gear
description: shimmy_damper (50 N m s/rad) in a lockstep loop, theta kicked to 0.01 rad at 10 m/s
expected_verdict: pass
clock: {mode: lockstep, dt: 0.001, publish_every: 1}
duration: 1.0                       # s of sim time
gear:
  config: baseline.yaml             # shipped; a path is relative to this file
  overrides: {gear: {Omega: 0.5}}
  torsion: linear
runway: {class: none}
speed: {start: 10.0}                # m/s, held (no segments)
controller:
  command: shimmy_damper --ros-args -p gain:=50.0
faults:
  initial_disturbance: {yaw_angle: 0.01}   # rad, via ~/reset_to
criteria:
  - no_divergence
  - max_abs: {field: yaw_angle, below: 0.02}              # rad
  - settles: {field: yaw_angle, below: 1.0e-4, after: 0.5}   # rad after s
  - decay: {field: yaw_angle, after: 0.02, rate_below: -15.0, floor: 1.0e-7}  # 1/s
