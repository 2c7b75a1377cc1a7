name: long_course
description: >
  A 4.5 m course with four obstacles on alternating sides of it (left, right,
  left, right), each close enough to the course that the robot must go round
  it, the next one 0.9-1.0 m further on: the avoidance of one leads toward the
  next. Two cylinders and two boxes, all landmarks, and two poles off the way.
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 4.5, y: 0.0}
obstacles:
  - {shape: cylinder, x: 0.8, y: 0.06, radius: 0.07, height: 0.8, landmark: true}
  - {shape: box, x: 1.75, y: -0.08, size: [0.14, 0.16, 0.8], yaw: 0.2, landmark: true}
  - {shape: cylinder, x: 2.7, y: 0.1, radius: 0.06, height: 0.8, landmark: true}
  - {shape: box, x: 3.65, y: -0.05, size: [0.12, 0.18, 0.8], yaw: -0.3, landmark: true}
landmarks:
  - {x: 1.2, y: 1.4, radius: 0.04}
  - {x: 3.2, y: -1.4, radius: 0.04}
motion_noise_q: 0.02
