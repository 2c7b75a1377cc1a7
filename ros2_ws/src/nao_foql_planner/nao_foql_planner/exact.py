"""The exact baseline `astar`: the shortest safe path on the board, by A* search.

What a user who only wants the robot to arrive would pick, and the limit the
learners are measured against. The board's moves are unit steps on a 4-connected
grid, so the Manhattan distance to the target in cells is an admissible and
consistent heuristic: the first time the target is taken from the open list,
its path is a shortest one. Among equally short paths it keeps the one found
first, exploring the moves in ACTIONS order (forward first). It uses the
board's transition tables only (what is safe, where a move leads); the
breadth-first referee (referee.py) checks it, independently.
"""
import heapq

import numpy as np

from nao_foql_planner.checkerboard import Board


def astar_path(board: Board) -> list[int] | None:
    """States of a shortest path from start to target through safe states only, or None if there is none."""
    if board.start == board.target:
        return [board.start]
    columns = board.shape[1]
    target_i, target_j = divmod(board.target, columns)
    i, j = np.divmod(np.arange(board.n_states), columns)
    heuristic = (np.abs(i - target_i) + np.abs(j - target_j)).tolist()
    moves = (board.valid & ~board.collides).tolist()
    next_state = board.next_state.tolist()
    cost, parent, order = {board.start: 0}, {board.start: None}, 0
    frontier = [(heuristic[board.start], order, board.start)]
    closed = set()
    while frontier:
        _, _, state = heapq.heappop(frontier)
        if state == board.target:
            path = [state]
            while parent[path[-1]] is not None:
                path.append(parent[path[-1]])
            return path[::-1]
        if state in closed:
            continue
        closed.add(state)
        for action, allowed in enumerate(moves[state]):
            reached = next_state[state][action]
            if allowed and reached != state and cost[state] + 1 < cost.get(reached, board.n_states + 1):
                cost[reached], parent[reached] = cost[state] + 1, state
                order += 1
                heapq.heappush(frontier, (cost[reached] + heuristic[reached], order, reached))
    return None
