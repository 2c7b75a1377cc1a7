name: patrol
description: >
  Two obstacles go back and forth across the 3.5 m course, out of phase,
  from the robot's first step: a 0.25 m-radius cylinder at x = 1.2
  (pingpong between y = -1.3 and 1.3 at 0.25 m/s, a 20.8 s period) and a
  0.5 m x 0.5 m box at x = 2.4 (between y = 1.3 and -1.3 at 0.35 m/s,
  14.9 s). Both are wider than FastSLAM's landmark clusters (at most 0.4 m)
  and neither is a landmark; four poles off the way are.
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 3.5, y: 0.0}
obstacles:
  - {shape: cylinder, radius: 0.25, height: 1.7,
     motion: {waypoints: [[1.2, -1.3], [1.2, 1.3]], speed: 0.25, mode: pingpong}}
  - {shape: box, size: [0.5, 0.5, 1.0],
     motion: {waypoints: [[2.4, 1.3], [2.4, -1.3]], speed: 0.35, mode: pingpong}}
landmarks:
  - {x: 0.5, y: -1.2, radius: 0.04}
  - {x: 1.8, y: 1.4, radius: 0.04}
  - {x: 3.0, y: -1.3, radius: 0.04}
  - {x: 3.8, y: 1.0, radius: 0.04}
motion_noise_q: 0.02
