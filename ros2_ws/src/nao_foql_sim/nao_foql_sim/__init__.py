"""pybullet NAO simulator node (URDF from primitives, head laser, walking with drift, /clock) and the real-NAO bridge, with the same topics."""
