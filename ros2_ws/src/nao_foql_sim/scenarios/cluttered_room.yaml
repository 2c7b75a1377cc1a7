name: cluttered_room
description: >
  Five small poles and boxes scattered around a diagonal course from (0, 0)
  to (2.8, 0.8), two landmark poles off the way. The planner's board is laid
  along the diagonal.
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 2.8, y: 0.8}
obstacles:
  - {shape: cylinder, x: 0.77, y: 0.22, radius: 0.08, height: 0.8, landmark: true}
  - {shape: box, x: 1.25, y: -0.3, size: [0.2, 0.2, 0.8], yaw: 0.3, landmark: true}
  - {shape: cylinder, x: 1.3, y: 0.9, radius: 0.1, height: 0.8, landmark: true}
  - {shape: box, x: 2.2, y: 0.55, size: [0.25, 0.15, 0.8], yaw: -0.4, landmark: true}
  - {shape: cylinder, x: 1.9, y: 1.3, radius: 0.06, height: 0.8, landmark: true}
landmarks:
  - {x: 0.3, y: -1.7, radius: 0.04}
  - {x: 3.0, y: -0.5, radius: 0.04}
motion_noise_q: 0.02
