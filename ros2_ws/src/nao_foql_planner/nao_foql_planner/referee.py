"""The referee: the shortest safe path on the board by breadth-first search.

It evaluates the learners (is the greedy path optimal?) and lets the planner
fail at once when no safe path exists; it never guides learning: no action
choice, reward, Q value or stop decision depends on it.
"""
from collections import deque

from nao_foql_planner.checkerboard import Board


def shortest_path(board: Board) -> list[int] | None:
    """States of a shortest path from start to target through safe states only, or None if there is none."""
    if board.start == board.target:
        return [board.start]
    moves = (board.valid & ~board.collides).tolist()
    next_state = board.next_state.tolist()
    parent = {board.start: None}
    frontier = deque([board.start])
    while frontier:
        state = frontier.popleft()
        for action, allowed in enumerate(moves[state]):
            reached = next_state[state][action]
            if allowed and reached not in parent:
                parent[reached] = state
                if reached == board.target:
                    path = [reached]
                    while parent[path[-1]] is not None:
                        path.append(parent[path[-1]])
                    return path[::-1]
                frontier.append(reached)
    return None


def optimal_steps(board: Board) -> int | None:
    """Number of moves of the shortest safe path, or None if the target cannot be reached safely."""
    path = shortest_path(board)
    return None if path is None else len(path) - 1
