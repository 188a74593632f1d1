# A robot node's answer to each step of the simulation clock, published after its cmd_vel.
# Topic: /<robot>/status.
uint8 READY=0               # started and connected, waiting for the first step
uint8 TRACKING=1            # following a fresh reference
uint8 HOLDING=2             # the plan is over: at rest at the goal
uint8 LEADER_LOST=3         # no leader state for longer than the timeout: braking, then holding
uint8 WAITING_FOR_LEADER=4  # no leader state received yet
uint8 SAFETY_NONE=0         # the safety filter kept the tracking law's command
uint8 SAFETY_ADJUSTED=1     # it changed the command as little as keeps every neighbour and obstacle clear
uint8 SAFETY_BLOCKED=2      # no command keeps them clear: braking to a stop

std_msgs/Header header            # stamp: the step's time (sim time)
uint8 status
geometry_msgs/Twist command       # the command just published on cmd_vel
uint32 dropped_messages           # malformed, out-of-range or stale messages dropped so far
uint8 safety                      # what the safety filter did to the command (SAFETY_*)
geometry_msgs/Twist safety_change # the command minus the tracking law's
