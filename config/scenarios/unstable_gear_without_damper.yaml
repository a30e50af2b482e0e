# The gear of damper_stabilises_unstable_gear.yaml without its damper: expected to fail (it diverges).
# Omega = 0.5: the linear gear is unstable above 7.85 km/h; at 10 m/s its worst mode grows at
# +9.3 1/s, and with a rate damper of 50 N m s/rad it decays at -28.7 1/s (core.stability).
name: unstable_gear_without_damper
description: the same gear and kick with no controller, the shimmy grows until the model diverges
expected_verdict: fail
clock: {mode: lockstep, dt: 0.001, publish_every: 1}
duration: 1.0                       # s of sim time
gear:
  config: baseline.yaml             # shipped; a path is relative to this file
  overrides: {gear: {Omega: 0.5}}
  torsion: linear
runway: {class: none}
speed: {start: 10.0}                # m/s, held (no segments)
controller: none
faults:
  initial_disturbance: {yaw_angle: 0.01}   # rad, via ~/reset_to
criteria:
  - no_divergence
  - max_abs: {field: yaw_angle, below: 0.02}              # rad
  - settles: {field: yaw_angle, below: 1.0e-4, after: 0.5}   # rad after s
  - decay: {field: yaw_angle, after: 0.02, rate_below: -15.0, floor: 1.0e-7}  # 1/s
