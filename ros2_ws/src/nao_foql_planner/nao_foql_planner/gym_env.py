"""The checkerboard as a Gymnasium environment, so that any RL agent can take on the paper's task.

    import gymnasium
    import nao_foql_planner.gym_env  # registers the id
    env = gymnasium.make('NaoFoql/Checkerboard-v0', board=board)   # or problem_seed=N: a generated board

- actions: Discrete(4) in the paper's order ACTIONS (forward, backward, left, right along the course);
- observation: the state index (Discrete(n_states), i * shape[1] + j as in checkerboard.Board), starting at
  the board's start (reset(options={'state': s}) starts elsewhere, for exploring starts);
- rewards: Eq. 6, the board's tables: +target_reward on entering the target, danger_reward on entering the
  danger area, 0 otherwise;
- episode rules: those of the board's PlannerConfig. Reaching the target ends the episode (terminated), and so
  does a collision with collision='terminate'; with 'bounce' the robot stays where it was and goes on. The
  step cap max_steps_per_episode truncates. A move off the board with off_board='mask' is not available:
  info['action_mask'] marks the available moves (1) of the new state, and an unavailable move leaves the
  robot where it is with reward 0 (a learner that respects the mask never makes one).

info also holds 'collision' and 'reached' for the move just made.
"""
import gymnasium
import numpy as np
from gymnasium import spaces

from nao_foql_planner.boards import random_problem
from nao_foql_planner.checkerboard import ACTIONS, Board, build_board

ENV_ID = 'NaoFoql/Checkerboard-v0'


class CheckerboardEnv(gymnasium.Env):
    """One board (the given one, or generated problem `problem_seed`) as an episodic MDP."""

    metadata = {'render_modes': []}

    def __init__(self, board: Board | None = None, problem_seed: int = 0):
        if board is not None and not isinstance(board, Board):
            raise ValueError(f'board must be a nao_foql_planner Board, got {board!r}')
        self.board = board if board is not None else build_board(*random_problem(problem_seed))
        self.action_space = spaces.Discrete(len(ACTIONS))
        self.observation_space = spaces.Discrete(self.board.n_states)
        self._state = self.board.start
        self._steps = 0

    def _info(self, collision=False, reached=False):
        return {'action_mask': self.board.valid[self._state].astype(np.int8), 'collision': bool(collision),
                'reached': bool(reached)}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        state = self.board.start if not options or 'state' not in options else options['state']
        if not isinstance(state, (int, np.integer)) or not 0 <= state < self.board.n_states:
            raise ValueError(f'options["state"] must be a state index in [0, {self.board.n_states}), got {state!r}')
        self._state, self._steps = int(state), 0
        return self._state, self._info()

    def step(self, action):
        if not self.action_space.contains(action):
            raise ValueError(f'action must be one of 0..3 ({", ".join(ACTIONS)}), got {action!r}')
        board, state, action = self.board, self._state, int(action)
        reward = float(board.reward[state, action])
        terminated = bool(board.terminal[state, action])
        collision, reached = board.collides[state, action], board.reaches[state, action]
        self._state = int(board.next_state[state, action])
        self._steps += 1
        truncated = not terminated and self._steps >= board.config.max_steps_per_episode
        return self._state, reward, terminated, truncated, self._info(collision, reached)


if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point='nao_foql_planner.gym_env:CheckerboardEnv')
