name: enclosed_goal
description: >
  The goal lies in a closed square of four 0.8 m walls (0.9 m long, 0.1 m
  thick boxes), 0.35 m from the side walls and 0.40 m from the others: on the
  edge of the planner's 0.35 m danger area (a goal at the safe distance counts
  as inside), and no safe path reaches it. With the walls 0.05 m farther out
  (the goal free) the learner circled the enclosure until the 20-plans rule
  ended the mission 35-99 s after the goal's acceptance (3 seeds). Expected outcome: exit code 3,
  "bringup: goal unreachable: ...", within the planner's stated budget. The
  walls are not landmarks; a pole off the way is.
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 2.5, y: 0.0}
expected: unreachable
obstacles:
  - {shape: box, x: 2.05, y: 0.0, size: [0.1, 0.9, 0.8], landmark: false}
  - {shape: box, x: 2.95, y: 0.0, size: [0.1, 0.9, 0.8], landmark: false}
  - {shape: box, x: 2.5, y: 0.4, size: [0.9, 0.1, 0.8], landmark: false}
  - {shape: box, x: 2.5, y: -0.4, size: [0.9, 0.1, 0.8], landmark: false}
landmarks:
  - {x: 1.0, y: -1.3, radius: 0.04}
motion_noise_q: 0.02
