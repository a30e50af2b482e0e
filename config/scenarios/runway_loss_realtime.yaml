# The runway node stops (SIGSTOP) for 0.6 s of wall time in the middle of a realtime run with the
# damper in the loop: the gear's excitation watchdog (excitation_timeout) declares the loss and
# applies excitation_loss: zero (roll moment and vertical force zeroed, the speed kept) until the
# runway is continued (SIGCONT); the loop must stay stable through it and after. The gear is the
# baseline (stable without the damper): on the wall clock a busy machine delays the controller's
# answers, so the bounds are loose; the deterministic loss is runway_loss_lockstep.yaml.
name: runway_loss_realtime
description: realtime, baseline gear with shimmy_damper on a smooth runway, runway stopped at 0.8 s for 0.6 s
expected_verdict: pass
clock: {mode: realtime, dt: 0.001, publish_every: 1}
duration: 2.0
gear:
  torsion: linear
  parameters: {excitation_timeout: 0.2, excitation_loss: zero}
runway: {class: smooth-correlated, seed: 2}
speed: {start: 10.0}
controller:
  command: shimmy_damper --ros-args -p gain:=50.0
faults:
  runway_loss: {at: 0.8, for: 0.6, how: stop}   # sim s, wall s; how: stop (SIGSTOP/SIGCONT) | kill (SIGKILL, restart)
criteria:
  - no_divergence
  - max_abs: {field: yaw_angle, below: 0.1}            # rad
  - max_abs: {field: lateral_acceleration, below: 500.0}   # m/s^2
