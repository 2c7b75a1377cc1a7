name: low_obstacles
description: >
  The paper's layout with obstacles only 0.6 m tall: the head laser's plane
  is at 0.58 m (urdf/nao.urdf), so they are seen with 2 cm to spare. A third,
  wider box beyond the first two. All are landmarks; the pole is the paper's.
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 3.0, y: 0.0}
obstacles:
  - {shape: cylinder, x: 0.595, y: -0.01, radius: 0.05, height: 0.6, landmark: true}
  - {shape: box, x: 1.17, y: -0.29, size: [0.10, 0.18, 0.6], yaw: 0.0, landmark: true}
  - {shape: box, x: 2.2, y: 0.1, size: [0.2, 0.3, 0.6], yaw: 0.4, landmark: true}
landmarks:
  - {x: 1.6, y: 1.0, radius: 0.04, height: 1.0}
motion_noise_q: 0.02
