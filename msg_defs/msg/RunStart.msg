# The start of a run of gear_dynamics, on /gear/run_start: sent when the node starts (run 0 at t = 0)
# and at every ~/reset and ~/reset_to (run_id + 1), reliable and transient-local with depth 1, so a
# node that (re)starts later is handed the current run's start. In lockstep the runway reads it to
# tell a new run from the run going on where /clock alone cannot: a ~/reset_to forward in time, or
# to the time the gear is at (docs/nodes.md, "The runway in lockstep").
#
# Every field after the header is 8 bytes wide (no trailing CDR padding; see GearState.msg).

std_msgs/Header header         # stamp: simulation time of the run's first step, t = start_step dt
uint64 run_id                  # the run's number, as GearState.run_id (0 at the node's start)
uint64 start_step              # k of the run's first step
