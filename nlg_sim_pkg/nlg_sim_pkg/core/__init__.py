"""Physics core of nlg-sim: numpy only, no ROS (see docs/physics.md)."""
