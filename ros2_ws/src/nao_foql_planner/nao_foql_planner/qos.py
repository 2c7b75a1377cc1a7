"""The QoS of the planner's and the monitor's topics (the contract their readers must match)."""
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# The current plan, goal, alert and map: a late subscriber (`ros2 topic echo`, a restarted node) gets the last.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
# Goal decisions are events: several can come within milliseconds (a burst of bad goals), and a depth of 1
# would keep only the last; late joiners get the recent ones, which every reader matches to its goal by stamp.
GOAL_STATUS_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
