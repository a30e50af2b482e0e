"""The parts gear_dynamics is built from (docs/nodes.md, "How gear_dynamics is built").

``gear_run`` is the run itself, every decision of the node, without ROS (what it needs of ROS comes
in as ``RunIO``). It is composed of ROS-free parts, each tested on its own with a fake clock:
``lockstep_gate`` (the lockstep handshake), ``realtime_pacer`` (due steps, deadlines, lateness,
pauses), ``input_latches`` (validate, hold and time out the torque and the excitation),
``run_status`` (the /diagnostics level, message and values), ``reset_request`` (~/reset_to checked),
``specs`` (the parameters); ``pacing_thread`` is the realtime thread (sleeps to deadlines, gives way
to executor callbacks, demotes itself). ROS-facing: ``polled_intake``, the realtime pacer's own
subscriptions (the one use of rclpy's private layer), and ``state_output``, the /gear/state and
/clock publishers (CDR packing, re-offer, the sim clock's period).
"""
