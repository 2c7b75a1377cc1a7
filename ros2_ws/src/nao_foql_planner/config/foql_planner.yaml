# foql_planner: the goal in force and checkerboard FOQL planning on each obstacle alert
# (paper section 3.3; docs/planner.md). Every parameter may change at runtime (`ros2 param set`);
# a change applies from the next plan and is refused, with the reason, if invalid.
foql_planner:
  ros__parameters:
    algorithm: foql             # traditional | optimized | foql
    max_episodes: 200           # learning stops earlier once the greedy path is safe and stable
    seed: 0                     # action-selection seed (the n-th plan uses seed + n)
    use_landmarks: true         # add FastSLAM landmarks near the robot to the obstacle points
    landmark_radius: 1.5        # [m]
    # The one goal rule (nao_foql_planner/goals.py): frame map/odom/base_link, finite, within reach,
    # outside the danger area of known obstacles.
    max_goal_distance_m: 20.0
    goal_duplicate_tolerance_m: 0.01  # a goal this close to the one in force changes nothing
    # Honest ends (nao_foql_planner/progress.py): the goal is unreachable when it lies in the danger
    # area this long, or the robot makes no progress.
    goal_blocked_timeout_s: 3.0
    progress_timeout_s: 40.0          # walking time (planning excluded) without progress along the route [s]
    yield_timeout_s: 120.0            # time standing for moving bodies (/foql/yield) without progress; not walking time [s]
    progress_min_improvement_m: 0.1
    max_plans_without_progress: 20    # plans in a row while the straight-line distance to the goal never drops
    # Checkerboard model and learners (defaults from the paper).
    cell_size_m: 0.1
    margin_m: 0.4
    # The paper's safe distance is 0.3 m. The board knows only what the laser has seen (never an
    # obstacle's unseen far side); on the paper scenario, paths planned at 0.3 m from the
    # trigger-pose returns came within 0.255 m of the true surfaces (6 trigger poses x 3
    # learners x 4 seeds), at 0.32 m within 0.303 m. In whole missions 0.32 m was not enough:
    # tracking and localisation errors (2-5 cm) and corners seen late took 5 of 36 bench runs
    # under 0.28 m (worst 0.247 m); at 0.35 m (with the monitor's path_clearance 0.30 m) 15 runs
    # of the five tightest scenarios kept 0.302-0.357 m (README, Mission bench).
    safe_distance_m: 0.35
    target_reward: 100.0        # Eq. 6
    danger_reward: -100.0       # Eq. 6
    gamma: 0.9                  # Eq. 4
    k: 2.0                      # Eq. 5
    danger_q: -10.0             # Eq. 7
    fis_danger_reading: state   # state | move (what Eq. 7's danger initialisation applies to)
    # Deployment reading of the episode rules (the library's defaults are the paper's reading,
    # used by scripts/compare_learners.py). With 'terminate' (a collision ends the episode),
    # traditional and optimized Q-learning never learn a safe path on the paper's board
    # (docs/planner.md: 0/200 seeds), so the robot would be held for ever. With 'bounce'
    # (-100, the robot stays, the episode goes on) and a 1000-step cap, all three learners
    # found a safe path for 20/20 seeds (median 22, 59, 38 episodes: traditional, optimized, foql).
    collision: bounce           # terminate | bounce
    off_board: mask             # mask | danger
    max_steps_per_episode: 1000
    stable_episodes: 5
    # The path the robot follows (nao_foql_planner/smoothing.py, docs/planner.md): the cell path smoothed
    # into shortcuts and rounded corners that keep safe_distance_m from every obstacle point, on /foql/path;
    # the cell path itself is always on /foql/path_raw. false: follow the raw cell path (the paper's).
    path_smoothing: true
    corner_radius_m: 0.3        # largest arc of a smoothed corner [m]; 0: sharp corners
