# What every robot broadcasts, at the UWB rate, for the safety filters of the robots near it: its
# estimated pose, its speeds (encoders) and how sure it is of its position. Topic: /<robot>/neighbor_state.
std_msgs/Header header      # stamp: plan time as ROS time; frame_id: "map"
float64 plan_time           # s from the start of the plan (exact; the stamp rounds it to ns)
geometry_msgs/Pose2D pose   # estimated pose in the map frame, theta in (-pi, pi]
float64 v                   # m/s, the robot's speed from its encoders
float64 omega               # rad/s, positive counter-clockwise
float64 position_std        # m: the square root of the largest eigenvalue of its (x, y) covariance
