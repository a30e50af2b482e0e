# A taxi run of the free-play gear on a rough runway: hold, accelerate to 90 km/h, hold, brake to a
# stop. Inside the free-play gap the torsion spring is absent and that system is unstable from
# 10.8 km/h (nlg-analyze critical-speed --model in-gap), so the yaw never rests in the gap; the
# requirement is a bound on the peak lateral acceleration of the strut and at the hub.
name: freeplay_taxi_ramp
description: free-play gear, rough-correlated runway, 5 -> 25 m/s at 12 m/s^2, brake at 15 m/s^2, no controller
expected_verdict: pass
# a state every 4 steps (250 Hz): without a controller the lockstep gear outruns what the recorder can
# take at a state a step, and a bag with gaps cannot be judged (nlg-scenario says so)
clock: {mode: lockstep, dt: 0.001, publish_every: 4}
duration: 3.8
gear: {torsion: free-play}
runway: {class: rough-correlated, seed: 3}
speed:
  start: 5.0                            # m/s
  segments:
    - hold: 0.2                         # s
    - ramp: {to: 25.0, rate: 12.0}      # m/s at m/s^2
    - hold: 0.3
    - brake: {rate: 15.0}               # m/s^2 down to 0 (or to: V)
controller: none
criteria:
  - no_divergence
  - max_abs: {field: lateral_acceleration, below: 400.0}        # m/s^2
  - max_abs: {field: hub_lateral_acceleration, below: 600.0}    # m/s^2
