"""The parts gear_dynamics is built from (docs/nodes.md, "How gear_dynamics is built").

ROS-free, each tested on its own with a fake clock: ``lockstep_gate`` (the lockstep handshake),
``realtime_pacer`` (due steps, deadlines, lateness, pauses), ``input_latches`` (validate, hold and
time out the torque and the excitation), ``run_status`` (the /diagnostics level and message),
``reset_request`` (~/reset_to checked), ``specs`` (the parameters). ROS-facing: ``polled_intake``,
the realtime pacer's own subscriptions (the one use of rclpy's private layer).
"""
