"""The checkerboard as a Gymnasium environment: the checker, and every transition against the board's tables."""
import gymnasium
import pytest
from gymnasium.utils.env_checker import check_env

from nao_foql_planner.checkerboard import build_board
from nao_foql_planner.config import PlannerConfig
from nao_foql_planner.gym_env import ENV_ID, CheckerboardEnv


def test_the_registered_environment_passes_gymnasiums_checker(paper_board):
    env = gymnasium.make(ENV_ID, board=paper_board)
    check_env(env.unwrapped)
    observation, info = env.reset(seed=0)
    assert observation == paper_board.start and env.observation_space.n == paper_board.n_states
    assert env.action_space.n == 4 and info['action_mask'].tolist() == paper_board.valid[paper_board.start].tolist()


@pytest.mark.parametrize('options', [{}, {'collision': 'bounce', 'off_board': 'danger'}])
def test_every_state_and_action_is_the_boards_transition_and_eq_6_reward(paper_problem, options):
    board = build_board(*paper_problem, PlannerConfig(**options))
    env = CheckerboardEnv(board)
    for state in range(board.n_states):
        for action in range(4):
            env.reset(options={'state': state})
            arrived, reward, terminated, truncated, info = env.step(action)
            assert arrived == board.next_state[state, action]
            assert reward == board.reward[state, action]
            assert terminated == board.terminal[state, action] and not truncated
            assert info['collision'] == board.collides[state, action]
            assert info['reached'] == board.reaches[state, action]


def test_episodes_end_as_the_planner_config_says(paper_problem):
    board = build_board(*paper_problem, PlannerConfig(max_steps_per_episode=3))
    env = CheckerboardEnv(board)
    env.reset()
    outcomes = [env.step(1)[2:4] for _ in range(3)]  # backwards, away from the target: never terminal
    assert outcomes == [(False, False), (False, False), (False, True)]  # the cap truncates at the third move


def test_bad_inputs_are_refused(paper_board):
    env = CheckerboardEnv(paper_board)
    with pytest.raises(ValueError, match='state'):
        env.reset(options={'state': paper_board.n_states})
    env.reset()
    with pytest.raises(ValueError, match='action'):
        env.step(4)
    with pytest.raises(ValueError, match='board'):
        CheckerboardEnv(board='paper')
    assert CheckerboardEnv(problem_seed=3).board.n_states > 0  # a generated board by default
