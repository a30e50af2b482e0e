# Delay margin of the example damper, part 1: the state the controller sees is 2 ms old (the
# gear's sensor model, sensor_delay = faults.state_delay). An outside controller measured a decay
# at +2 steps of 1 ms, a limit cycle at +5 and divergence at +10 on this case; with 2 ms the
# kicked shimmy must still decay. delay_margin_10ms.yaml is part 2 (expected to fail). The
# verdict reads the true state (/gear/state_true) when the bag holds it.
name: delay_margin_2ms
description: Omega 0.5 gear, shimmy_damper 50 N m s/rad in a lockstep loop, the state delayed by 2 ms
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
  state_delay: 0.002              # s (whole publication periods)
criteria:
  - no_divergence
  - settles: {field: yaw_angle, below: 1.0e-3, after: 0.8}
  - decay: {field: yaw_angle, after: 0.02, rate_below: 0.0, floor: 1.0e-7}
