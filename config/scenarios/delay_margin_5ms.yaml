# Delay margin of the example damper, part 2: the state the controller sees is 5 ms old. One step
# more than delay_margin_4ms.yaml and the loop loses the shimmy: it grows (the offline core:
# +17 1/s) until the model diverges: expected to fail. The verdict reads the true state
# (/gear/state_true).
name: delay_margin_5ms
description: Omega 0.5 gear, shimmy_damper 50 N m s/rad in a lockstep loop, the state delayed by 5 ms
expected_verdict: fail
clock: {mode: lockstep, dt: 0.001, publish_every: 1}
duration: 1.0
gear:
  overrides: {gear: {Omega: 0.5}}
  torsion: linear
runway: {class: none}
speed: {start: 10.0}
controller:
  command: shimmy_damper --ros-args -p gain:=50.0
faults:
  initial_disturbance: {yaw_angle: 0.01}
  state_delay: 0.005              # s (whole publication periods)
criteria:
  - no_divergence
  - settles: {field: yaw_angle, below: 1.0e-3, after: 0.8}
  - decay: {field: yaw_angle, after: 0.02, rate_below: 0.0, floor: 1.0e-7}
