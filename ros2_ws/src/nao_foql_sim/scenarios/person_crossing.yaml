name: person_crossing
description: >
  A person (a 0.25 m-radius, 1.7 m tall cylinder) crosses the 3 m course at
  x = 1.5 from right to left at 0.3 m/s, and back (pingpong between y = -1.8
  and y = 1.8), timed to meet the robot: walking at its 0.16 m/s top speed
  from the goal's acceptance, the robot's centre would reach x = 1.5 when the
  person's centre does (TIMING). Nothing else is in the way; three poles off
  the way are the landmarks. The person is never a landmark.
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 3.0, y: 0.0}
obstacles:
  - {shape: cylinder, radius: 0.25, height: 1.7,
     motion: {waypoints: [[1.5, -1.8], [1.5, 1.8]], speed: 0.3, mode: pingpong, start_delay: 3.5}}
landmarks:
  - {x: 0.8, y: -1.2, radius: 0.04}
  - {x: 0.6, y: 1.1, radius: 0.04}
  - {x: 2.3, y: 1.3, radius: 0.04}
  - {x: 3.2, y: -0.9, radius: 0.04}
motion_noise_q: 0.02
