"""The float64 fields of nlg_msgs/GearState, in the order of GearState.msg (ROS-free).

The gear node packs them in this order (nodes/wire.py), its sensor model names them
(nodes/gear/sensor_model.py), and a test checks the order against the generated message class.
"""

STATE_DOUBLES = ("speed", "distance", "lateral_deflection", "yaw_angle", "roll_angle", "tire_lateral_deflection",
                 "tire_twist", "lateral_velocity", "yaw_rate", "roll_rate", "lateral_acceleration",
                 "hub_lateral_acceleration", "torsional_moment", "steering_torque", "commanded_steering_torque",
                 "tire_side_force", "vertical_load")
