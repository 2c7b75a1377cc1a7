name: paper_with_walker
description: >
  The paper's scenario (paper_two_obstacles: the cylinder on the course, the
  box, the pole) with one person added: a 0.25 m-radius, 1.7 m tall cylinder
  crossing the course at x = 1.55, where the avoidance path of the paper
  scenario comes back to the course (1.5, 0), at 0.3 m/s between y = -1.4
  and y = 0.6 (pingpong, 13.3 s period; it turns 0.4 m short of the pole).
  Its clock starts at the robot's first step; it waits 7.8 s and reaches the
  course 4.7 s later, 12.5 s after the robot's first step: when the robot,
  in a bringup run of paper_two_obstacles, came back to the course at
  (1.5, 0.04) after its avoidance. The static obstacles and the pole are the
  landmarks, the person is not.
start: {x: 0.0, y: 0.0, yaw: 0.0}
goal: {x: 2.0, y: 0.0}
obstacles:
  - {shape: cylinder, x: 0.595, y: -0.01, radius: 0.05, height: 0.8, landmark: true}
  - {shape: box, x: 1.17, y: -0.29, size: [0.10, 0.18, 0.8], yaw: 0.0, landmark: true}
  - {shape: cylinder, radius: 0.25, height: 1.7,
     motion: {waypoints: [[1.55, -1.4], [1.55, 0.6]], speed: 0.3, mode: pingpong, start_delay: 7.8}}
landmarks:
  - {x: 1.6, y: 1.0, radius: 0.04}
motion_noise_q: 0.02
