# Steering (or shimmy-damper) torque applied by a controller to the nose gear.  SI units.

std_msgs/Header header         # stamp: the time (or lockstep step) this torque is meant for

float64 torque                 # [N·m], torque about the strut (swivel) axis, positive in +θ
