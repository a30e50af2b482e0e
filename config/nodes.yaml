# ROS 2 parameters of the live nodes (--ros-args --params-file config/nodes.yaml).
# Units in brackets; every parameter's range is in its descriptor (`ros2 param describe`, or
# `<executable> --help`). Values are as the nodes default to; edit a copy for a run.
# Doubles must be written with a decimal point (1.0, not 1): ROS parameters are typed.

speed_ramp:
  ros__parameters:
    start_speed: 0.0      # [m/s]   speed held before the ramp
    end_speed: 30.0       # [m/s]   speed at the end of the ramp, then held
    rate: 2.0             # [m/s^2] with the sign of end_speed - start_speed (0 if they are equal)
    hold_before: 0.0      # [s]     time at start_speed before the ramp
    segments: ""          # [-]     hold / ramp / brake segments from start_speed, e.g. "hold 1.0; ramp 30.0 2.0; brake 3.0" (core.speed_profile); empty: the ramp above
    publish_rate: 100.0   # [Hz]    of /nlg/speed_command
    on_end: hold          # hold | exit
    min_subscribers: 1    # [-]     wall clock: ramp time starts with this many speed-command subscribers

runway:
  ros__parameters:
    runway: smooth-correlated  # a class: smooth-correlated | smooth-uncorrelated | moderately-rough-correlated | rough-correlated | rough-uncorrelated | iso8608-A .. iso8608-H | houbolt | none; or a profile file (CSV, ERD: config/runways/README.md)
    seed: 1               # class: same seed, same runway realisation
    tracks: independent   # class: independent | isotropic (the two wheel tracks of one isotropic surface)
    units: ""             # file: units of unit-less CSV columns, m | ft (empty: the columns name them)
    extension: none       # file: past its end none (refused) | loop | mirror
    config_file: ""       # gear/runway parameter YAML; empty: the shipped baseline.yaml
    vertical_model: ""    # rigid-eq4 (Eq. 4) | tyre-spring (tyres + oleo, lift-off, N' >= 0) | "" (the config file's)
    rate: 500.0           # [Hz]    of /runway/excitation
    max_speed: 150.0      # [m/s]   speed commands above are rejected
    clock_mode: realtime  # realtime | fast (stream at rate) | lockstep (ahead of /clock; set use_sim_time: true)
    lookahead: 50         # [samples] lockstep: excitation published ahead of /clock
    ramp_node: speed_ramp # lockstep: the ramp is read from this node's parameters
    gear_node: gear_dynamics  # lockstep: dt (the sample spacing) is read from this node's parameters

gear_dynamics:
  ros__parameters:
    config_file: ""       # gear/runway parameter YAML; empty: the shipped baseline.yaml
    torsion: linear       # linear | free-play
    wheels: dual          # dual | single
    dt: 0.001             # [s]     fixed physics step
    integrator: exact     # exact (response to inputs held over each step) | newmark (the paper's scheme)
    publish_every: 1      # [steps] per /gear/state message (1 at dt 1 ms: 1 kHz; 10 (100 Hz) aliases the ~80 Hz torsion mode)
    clock_mode: realtime  # realtime | fast | lockstep (owns /clock; see docs/nodes.md "lockstep")
    clock_period: 0.01    # [s] fast, lockstep: /clock with a state once this much sim time passed since the last (0: every state; and on excitation waits)
    controller_in_loop: false  # lockstep: wait for the torque answering each published state
    wait_for_controller: false  # realtime, fast: publish state 0, hold at t = 0 until the first torque
    min_subscribers: 0    # step 0 waits for this many reliable /gear/state subscribers (every clock mode)
    initial_yaw_angle: 0.0  # [rad] theta at t = 0 (a disturbance to start from)
    realtime_priority: 50 # [-] realtime: SCHED_FIFO priority of the pacing thread (refused without CAP_SYS_NICE, or not keeping up: realtime_slice; 0: off)
    realtime_slice: 0.0001  # [s] realtime, not SCHED_FIFO: scheduler slice of the pacing thread (Linux >= 6.12; 0: kernel default)
    steering_timeout: 0.1 # [s]     older steering torque falls back to 0 (0: never)
    max_steering_torque: 5000.0  # [N m] larger |torque| is rejected
    torque_stamp_tolerance: 0.05  # [s] realtime, fast: a torque stamped later than now + this is rejected
    excitation_timeout: 1.0  # [s] realtime, fast: no valid excitation this long is a loss, WARN (0: never)
    excitation_loss: hold  # hold | zero | stop: what a lost excitation does to the run
    torque_limit_mode: reject  # reject | saturate: a torque over max_steering_torque refused, or clipped as an actuator does
    actuator_delay: 0.0   # [s]     steering actuator: transport delay of the command (whole steps; 0: none)
    actuator_bandwidth: 0.0  # [Hz] steering actuator: first-order lag (0: none)
    torque_rate_limit: 0.0  # [N m/s] steering actuator: largest |dT/dt| (0: none)
    sensor_noise: ""      # sensor model on /gear/state: "field=sigma, ..." (empty: none; true state on /gear/state_true)
    sensor_quantisation: ""  # sensor model: "field=step, ..." (empty: none)
    sensor_delay: 0.0     # [s]     sensor model: published values this old (whole publication periods)
    sensor_seed: 1        # [-]     sensor model: noise seed (with run_id: every run repeatable)
    stall_timeout: 2.0    # [s]     lockstep: one wait longer than this is a stall, WARN on /diagnostics
    stall_error_timeout: 10.0  # [s] lockstep: a stall longer than this is an ERROR (>= stall_timeout)

shimmy_damper:
  ros__parameters:
    gain: 50.0            # [N m s/rad] T = -gain * yaw_rate (the model's C_Sh, applied from outside)
    torque_limit: 2000.0  # [N m]   saturation of |T|
