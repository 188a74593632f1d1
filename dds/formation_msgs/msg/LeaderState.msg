# What a robot broadcasts, at the UWB rate, for the robots that follow it: the frame they follow (the
# leader's estimated pose; a tracking follower's reference pose, the frame it steers to) and the motion it
# is commanded to make (its reference's v, omega and their rates). Topic: /<robot>/leader_state.
std_msgs/Header header      # stamp: plan time as ROS time; frame_id: "map"
float64 plan_time           # s from the start of the plan (exact; the stamp rounds it to ns)
geometry_msgs/Pose2D pose   # the frame's pose in the map frame, theta in (-pi, pi]
float64 v                   # m/s
float64 omega               # rad/s, positive counter-clockwise
float64 accel               # m/s^2, dv/dt
float64 alpha               # rad/s^2, d(omega)/dt
