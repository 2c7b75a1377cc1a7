# One FastSLAM landmark estimate (from the highest-weight particle).
uint32 id
geometry_msgs/Point position    # map frame [m]; z is 0
float64[4] covariance           # 2x2 position covariance, row-major [m^2]
uint32 observations             # times this landmark was matched
