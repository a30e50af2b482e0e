# The runway node is killed (SIGKILL) at 0.4 s of sim time in a lockstep run with the damper in
# the loop and a new one is started 0.5 s (wall) later: the gear waits for the excitation of its
# next step, re-offers /clock, the new runway resumes at the gear's time (docs/nodes.md,
# "Restarts"), and the run goes on as if nothing had happened (the same states bit for bit as an
# uninterrupted run: tests/integration/test_nodes_lockstep.py).
name: runway_loss_lockstep
description: lockstep, Omega 0.5 gear with shimmy_damper on a smooth runway, runway killed at 0.4 s and restarted
expected_verdict: pass
clock: {mode: lockstep, dt: 0.001, publish_every: 1}
duration: 1.0
gear:
  overrides: {gear: {Omega: 0.5}}
  torsion: linear
runway: {class: smooth-correlated, seed: 2}
speed: {start: 10.0}
controller:
  command: shimmy_damper --ros-args -p gain:=50.0
faults:
  initial_disturbance: {yaw_angle: 0.01}
  runway_loss: {at: 0.4, for: 0.5, how: kill}
criteria:
  - no_divergence
  - max_abs: {field: yaw_angle, below: 0.02}
  - max_abs: {field: lateral_acceleration, below: 100.0}
