# State of the 5-DOF dual-wheel nose landing gear shimmy model at one integration step.
# Symbols are those of the paper (lateral response of a nose-wheel landing gear to ground-induced
# excitation): y strut lateral deflection, theta (θ) yaw/swivel angle, alpha (α) wheel roll,
# Delta (Δ) tire lateral deflection, psi (ψ) tire twist.  SI units throughout.
#
# Field layout: the bools come right after the header and every other field is 8 bytes wide, so
# the CDR content ends on an 8-byte boundary and the serializer leaves no trailing padding
# (rosbags refuses a message with more than 3 trailing bytes).  Keep new fields 8 bytes wide,
# or add new bools next to the existing ones.

std_msgs/Header header         # stamp: simulation time of this step

# --- status flags ---
bool free_play_contact         # true when |θ| >= θ_fp: the strut torsional spring is engaged (Eq. 24)
bool wheel_unloaded            # true when N' = N - F_zex <= 0: the wheel leaves the ground, model outside validity

# --- operating point ---
float64 speed                  # V [m/s], forward (taxi) speed
float64 distance               # x [m], distance travelled along the runway

# --- the five degrees of freedom ---
float64 lateral_deflection     # y [m], strut lateral deflection
float64 yaw_angle              # θ [rad], yaw (swivel) angle of the wheel assembly about the strut axis
float64 roll_angle             # α [rad], roll of the wheel plane about the fore-aft axis
float64 tire_lateral_deflection  # Δ [m], lateral deflection of the tire contact patch w.r.t. the wheel plane
float64 tire_twist             # ψ [rad], twist of the tire contact patch w.r.t. the wheel plane

# --- rates ---
float64 lateral_velocity       # ẏ [m/s]
float64 yaw_rate               # θ̇ [rad/s]
float64 roll_rate              # α̇ [rad/s]

# --- derived outputs ---
float64 lateral_acceleration   # ÿ [m/s^2], strut lateral acceleration (the quantity plotted in the paper)
float64 hub_lateral_acceleration  # ÿ + L·θ̈ [m/s^2], lateral acceleration at the wheel hub (L: caster/trail)
float64 torsional_moment       # M_θ [N·m], strut torsional moment with free play (Eq. 24)
float64 steering_torque        # [N·m], steering torque applied about the strut axis, positive in +θ (after the actuator)
float64 commanded_steering_torque  # [N·m], the controller's command held for this step (before the actuator model)
float64 tire_side_force        # F_N [N], tire side force from lateral flexibility (Eq. 8)
float64 vertical_load          # N' = N - F_zex [N], vertical load on the nose gear with the runway excitation

uint64 step                    # integration step index k (t = k·dt)
uint64 run_id                  # run counter: 0 at start, +1 at every ~/reset and ~/reset_to (a controller
                               # sees a reset by it, not by guessing from stamps going back)
