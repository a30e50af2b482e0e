"""ROS 2 nodes of nlg-sim: one file per node, each turning topics, parameters and the clock into
calls of ``nlg_sim_pkg.core``."""
