# Forward-speed command of the aircraft along the runway (from a speed ramp).  SI units.

std_msgs/Header header         # stamp: the time this command applies to

float64 speed                  # V [m/s], commanded forward speed
float64 acceleration           # V̇ [m/s^2], feed-forward forward acceleration of the ramp
