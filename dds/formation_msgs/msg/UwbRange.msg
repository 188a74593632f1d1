# One tag-to-anchor range.
uint32 anchor   # index into the scenario's uwb.anchors
float64 range   # m, measured 3-D distance
