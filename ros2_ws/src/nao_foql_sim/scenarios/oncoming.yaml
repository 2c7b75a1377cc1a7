name: oncoming
description: >
  A person (a 0.25 m-radius, 1.7 m tall cylinder) waits off the course at
  (2.3, -1.6), steps onto it at x = 2.3 (0.45 m from the goal's surface
  distance: a person walking down the course from beyond the goal went
  through the goal, and the planner gave the goal up as blocked), walks
  toward the robot along the course at 0.3 m/s, turns off to the left at
  x = 1.3 and walks away round a 14.8 m loop behind the start ((1.3, 2.5),
  (-1.0, 2.5), (-1.0, -1.6)), back at its start 49 s later. Its clock starts
  at the robot's first step; it waits 0.7 s. A robot walking straight at
  0.16 m/s without reacting would touch it about 8.1 s after its first step,
  near x = 1.3-1.7, 1.2 s before the person turns off: the robot must stop
  or give way. Three poles off the way are the landmarks. The person is
  never a landmark.
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 3.0, y: 0.0}
obstacles:
  - {shape: cylinder, radius: 0.25, height: 1.7,
     motion: {waypoints: [[2.3, -1.6], [2.3, 0.0], [1.3, 0.0], [1.3, 2.5], [-1.0, 2.5], [-1.0, -1.6]], speed: 0.3,
              mode: loop, start_delay: 0.7}}
landmarks:
  - {x: 0.7, y: -1.1, radius: 0.04}
  - {x: 2.9, y: -1.2, radius: 0.04}
  - {x: 2.6, y: 1.2, radius: 0.04}
motion_noise_q: 0.02
