name: oncoming
description: >
  A person (a 0.25 m-radius, 1.7 m tall cylinder) stands beyond the goal at
  (3.9, 0) (0.65 m from the goal: at 0.6 m the planner rejected the goal as
  inside the danger area), walks toward the robot along its course at
  0.3 m/s from the robot's first step, turns off to the left at x = 1.3 and
  walks away, round a 12.4 m loop (1.3, 3.0), (4.5, 3.0), (4.5, 0) back to
  its start, 41 s later. A robot walking straight at 0.16 m/s without
  reacting would touch it about 7.7 s after its first step, near x = 1.6,
  1 s before the person turns off: the robot must stop or give way. Three
  poles off the way are the landmarks. The person is never a landmark.
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 3.0, y: 0.0}
obstacles:
  - {shape: cylinder, radius: 0.25, height: 1.7,
     motion: {waypoints: [[3.9, 0.0], [1.3, 0.0], [1.3, 3.0], [4.5, 3.0], [4.5, 0.0]], speed: 0.3, mode: loop,
              start_delay: 0.0}}
landmarks:
  - {x: 0.7, y: -1.1, radius: 0.04}
  - {x: 2.2, y: -1.2, radius: 0.04}
  - {x: 2.6, y: 1.2, radius: 0.04}
motion_noise_q: 0.02
