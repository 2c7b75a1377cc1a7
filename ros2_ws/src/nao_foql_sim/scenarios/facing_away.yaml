name: facing_away
description: >
  The robot starts facing away from the goal (yaw pi): it must turn round
  before walking, and the obstacle it meets then is not in its first scan's
  forward view. A cylinder on the course, a box beside it; the map frame is
  the start pose, so the goal lies at x = -2.5 in map.
start: {x: 0.0, y: 0.0, yaw: 3.14159265}
goal: {x: 2.5, y: 0.0}
obstacles:
  - {shape: cylinder, x: 1.0, y: 0.02, radius: 0.06, height: 0.8, landmark: true}
  - {shape: box, x: 1.6, y: 0.35, size: [0.15, 0.15, 0.8], yaw: 0.0, landmark: true}
landmarks:
  - {x: 2.0, y: -1.2, radius: 0.04}
motion_noise_q: 0.02
