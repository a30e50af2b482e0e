# Delay margin of the example damper, part 1: the state the controller sees is 4 ms old (the gear's
# sensor model, sensor_delay = faults.state_delay). With 4 steps of 1 ms the kicked shimmy still
# decays (the offline core: -12 1/s, against -33 1/s without delay); one step more and it grows
# (delay_margin_5ms.yaml, expected to fail): the pair locates the flip at 1-ms resolution, the
# example damper tolerates 4 ms. tests/unit/test_delay_margin_offline.py checks every delay from
# 0 to 10 steps offline (an outside controller measured a decay at +2, a limit cycle at +5 and
# divergence at +10). The verdict reads the true state (/gear/state_true).
name: delay_margin_4ms
description: Omega 0.5 gear, shimmy_damper 50 N m s/rad in a lockstep loop, the state delayed by 4 ms
expected_verdict: pass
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
  state_delay: 0.004              # s (whole publication periods)
criteria:
  - no_divergence
  - settles: {field: yaw_angle, below: 1.0e-3, after: 0.8}
  - decay: {field: yaw_angle, after: 0.02, rate_below: 0.0, floor: 1.0e-7}
