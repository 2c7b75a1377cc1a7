name: paper_with_walker
description: >
  The paper's scenario (paper_two_obstacles: the cylinder on the course, the
  box, the pole) with one person added: a 0.25 m-radius, 1.7 m tall cylinder
  that walks at 0.3 m/s from (0.9, 1.5) on the left onto the course at
  (1.38, 0.05), across the robot's avoidance path (which passes left of the
  cylinder at y = 0.3-0.35 and comes back to the course at (1.5, 0)), and
  back (pingpong, 5.1 s each way). Its turning point keeps 0.05 m from the
  box and 0.37 m (surface) from the goal: crossing the whole course at
  x = 1.55 put the person 0.31 m from the goal and the planner gave the goal
  up as blocked. Its clock starts at the robot's first step; it waits 6.8 s
  and reaches the avoidance path near x = 1.3 4.2 s later, 11 s after the
  robot's first step: when the robot got there in a bringup run of
  paper_two_obstacles (x = 1.0 at 9.1 s, 1.5 at 12.5 s). The static
  obstacles and the pole are the landmarks, the person is not.
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 2.0, y: 0.0}
obstacles:
  - {shape: cylinder, x: 0.595, y: -0.01, radius: 0.05, height: 0.8, landmark: true}
  - {shape: box, x: 1.17, y: -0.29, size: [0.10, 0.18, 0.8], yaw: 0.0, landmark: true}
  - {shape: cylinder, radius: 0.25, height: 1.7,
     motion: {waypoints: [[0.9, 1.5], [1.38, 0.05]], speed: 0.3, mode: pingpong, start_delay: 6.8}}
landmarks:
  - {x: 1.6, y: 1.0, radius: 0.04}
motion_noise_q: 0.02
