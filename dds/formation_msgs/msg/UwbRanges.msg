# One ranging round of one robot's UWB tag to the anchors that answered. Topic: /<robot>/uwb/ranges.
std_msgs/Header header   # stamp: when ranged; frame_id: "<robot>/uwb_tag"
UwbRange[] ranges
