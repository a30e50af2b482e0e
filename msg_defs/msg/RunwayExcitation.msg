# Runway excitation at the nose gear for one sample: the two wheel tracks (S_y apart) of one seeded
# runway realisation sampled at the distance travelled x(t) (Eqs. 1-6 of the paper).  SI units.
#
# Field layout: the bool comes right after the header and every other field is 8 bytes wide, so
# the CDR content ends on an 8-byte boundary with no trailing padding (see GearState.msg).

std_msgs/Header header         # stamp: the time this sample applies to

bool wheel_unloaded            # true when N - F_zex <= 0: the excitation lifts the wheel, model outside validity

float64 speed                  # V [m/s], forward speed at this sample
float64 acceleration           # V̇ [m/s^2], forward acceleration (a ramp changes the speed)
float64 distance               # x [m], distance travelled along the runway
float64 left_elevation         # Z_i [m], elevation of the left wheel track at x
float64 right_elevation        # Z_k [m], elevation of the right wheel track at x
float64 roll_excitation_angle  # α_ex [rad] = atan((Z_i - Z_k) / S_y) (Eq. 6)
float64 roll_moment            # M_αex [N·m] = K_α·α_ex, roll excitation moment (Eq. 5)
float64 vertical_force         # F_zex [N] = (N_ng/g)·d²Z/dt², vertical excitation at the contact point (Eq. 4)
