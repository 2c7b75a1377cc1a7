# foql_planner: checkerboard FOQL planning on each obstacle alert (paper section 3.3; docs/planner.md).
foql_planner:
  ros__parameters:
    algorithm: foql             # traditional | optimized | foql
    max_episodes: 200           # learning stops earlier once the greedy path is safe and stable
    seed: 0                     # action-selection seed (the n-th plan uses seed + n)
    use_landmarks: true         # add FastSLAM landmarks near the robot to the alert's obstacle points
    landmark_radius: 1.5        # [m]
    # Checkerboard model and learners (defaults from the paper).
    cell_size_m: 0.1
    margin_m: 0.4
    safe_distance_m: 0.3
    target_reward: 100.0        # Eq. 6
    danger_reward: -100.0       # Eq. 6
    gamma: 0.9                  # Eq. 4
    k: 2.0                      # Eq. 5
    danger_q: -10.0             # Eq. 7
    fis_danger_reading: state   # state | move (what Eq. 7's danger initialisation applies to)
    collision: terminate        # terminate | bounce
    off_board: mask             # mask | danger
    max_steps_per_episode: 200
    stable_episodes: 5
