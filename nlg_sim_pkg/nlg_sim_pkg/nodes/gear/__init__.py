"""The parts of the gear_dynamics node that need no ROS, each tested on its own with a fake clock."""
