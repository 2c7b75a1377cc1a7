name: paper_two_obstacles
description: >
  The simulation of the paper (section 4): NAO walks from (0, 0) to (2, 0);
  the cylinder on the course brings the laser's nearest return to 0.35 m at
  x = 0.2, where the avoidance starts; the laser returns of the two obstacles
  span 0.42 m across and 0.68 m along the course, so the checkerboard with
  0.4 m margins is 1.2 m x 1.5 m; the first safe point on the course beyond
  the box (its danger area reaches x = 1.4) is (1.5, 0). Both obstacles are
  landmarks; the pole is the third landmark, off the way (1.7 m from the
  trigger pose, outside the 1.5 m the planner looks at).
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 2.0, y: 0.0}
obstacles:
  - {shape: cylinder, x: 0.595, y: -0.01, radius: 0.05, height: 0.8, landmark: true}
  - {shape: box, x: 1.17, y: -0.29, size: [0.10, 0.18, 0.8], yaw: 0.0, landmark: true}
landmarks:
  - {x: 1.6, y: 1.0, radius: 0.04, height: 1.0}
motion_noise_q: 0.02
