name: wall_gap
description: >
  A 0.8 m high wall across the course at x = 1.2 with one 0.9 m gap, off the
  course to the left (y = 0.3 to 1.2): the robot must leave the course, pass
  the gap (0.9 m: 0.13 m to spare on each side of the 0.64 m that two safe
  distances take) and come back. The wall is two long boxes, not landmarks;
  four poles off the way are, two on each side of the wall (with the wall
  hiding what lies behind it, two poles left FastSLAM 0.08 m RMSE and the
  robot 0.18 m from a goal it believed it had reached).
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 2.5, y: 0.0}
obstacles:
  - {shape: box, x: 1.2, y: -0.6, size: [0.1, 1.8, 0.8], landmark: false}
  - {shape: box, x: 1.2, y: 1.7, size: [0.1, 1.0, 0.8], landmark: false}
landmarks:
  - {x: 0.5, y: -1.0, radius: 0.04}
  - {x: 2.2, y: 1.4, radius: 0.04}
  - {x: 2.9, y: -0.8, radius: 0.04}
  - {x: 3.0, y: 0.9, radius: 0.04}
motion_noise_q: 0.02
