name: narrow_passage
description: >
  A cylinder blocks the course; the short way round is a passage 0.75 m wide
  between it and a box on the left (one lane of checkerboard states, 0.4 m
  from the cylinder and 0.36 m from the box: NAO, 0.3 m wide, passes with
  0.2 m to spare). The gap on the right (0.3 m) is closed; the long ways
  round go outside the boxes. All three obstacles are landmarks.
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 2.5, y: 0.0}
obstacles:
  - {shape: cylinder, x: 0.815, y: 0.0, radius: 0.1, height: 0.8, landmark: true}
  - {shape: box, x: 0.815, y: 1.0, size: [0.28, 0.28, 0.8], landmark: true}
  - {shape: box, x: 0.815, y: -0.55, size: [0.28, 0.3, 0.8], landmark: true}
landmarks:
  - {x: 2.2, y: -1.2, radius: 0.04}
motion_noise_q: 0.02
