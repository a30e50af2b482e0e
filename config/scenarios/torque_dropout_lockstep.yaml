# The damper's command lost for 50 ms (a torque dropout: the torque_relay sends 0 N m for every
# answer to a state stamped inside the window) while the kicked Omega = 0.5 gear decays. Without
# its damper the gear grows at +9.3 1/s (core.stability), so over the window the shimmy grows by
# about 60 %; after it the damper takes it down again. The gear's own steering_torque field shows
# the zeros (the applied torque), /gear/steering_torque in the bag the damper's command.
name: torque_dropout_lockstep
description: lockstep, Omega 0.5 gear, shimmy_damper 50 N m s/rad, its torque dropped (0 N m) from 0.1 to 0.15 s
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
  initial_disturbance: {yaw_angle: 0.01}      # rad
  torque_dropouts: [{start: 0.1, end: 0.15}]  # s of sim time
criteria:
  - no_divergence
  - max_abs: {field: yaw_angle, below: 0.02}                  # rad
  - settles: {field: yaw_angle, below: 1.0e-4, after: 0.5}    # rad after s
