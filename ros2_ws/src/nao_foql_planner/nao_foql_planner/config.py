"""Every parameter of the checkerboard planner, with the paper's values as defaults.

The fields are flat so that a ROS node can fill them one-to-one from its
parameters: `PlannerConfig(**{name: value, ...})`.
"""
import math
from dataclasses import dataclass, field, fields

from nao_foql_planner.fis import PAPER_FIS, FuzzySystem

COLLISION_OPTIONS = ('terminate', 'bounce')
OFF_BOARD_OPTIONS = ('mask', 'danger')
FIS_DANGER_READINGS = ('state', 'move')


@dataclass(frozen=True)
class PlannerConfig:
    """Checkerboard model (section 3.3), learners (Eq. 4, 5, 7), episode rules and the deployment stop criterion.

    Episode rules the paper leaves open (see docs/planner.md for what they change):
    collision   'terminate': entering the danger area gives danger_reward and ends the episode (a collision
                ends the trial); 'bounce': it gives danger_reward, the robot stays where it was, the episode goes on.
    off_board   'mask': moves off the board are not available; 'danger': they count as entering the danger area.
    max_steps_per_episode   the step cap: an episode that has neither reached the target nor ended in a
                collision stops after this many moves (200, about the number of states of the paper's board,
                so that a learner that knows the way is never cut short).
    fis_danger_reading  what Eq. 7's "s in the danger area -> -10" applies to: 'state' (the paper's words:
                Q(s, .) for s in the danger area; with terminal collisions those entries are never read) or
                'move' (Q(s, a) for a move a from s into the danger area).
    stable_episodes  the planner stops learning once the greedy path reaches the target safely and has
                stayed the same for this many consecutive episodes (or at max_episodes).
    """
    cell_size_m: float = 0.1
    margin_m: float = 0.4
    safe_distance_m: float = 0.3
    target_reward: float = 100.0
    danger_reward: float = -100.0
    gamma: float = 0.9
    k: float = 2.0
    danger_q: float = -10.0
    fis_danger_reading: str = 'state'
    collision: str = 'terminate'
    off_board: str = 'mask'
    max_steps_per_episode: int = 200
    stable_episodes: int = 5
    fis: FuzzySystem = field(default=PAPER_FIS, compare=False)

    def __post_init__(self):
        for name in ('cell_size_m', 'margin_m', 'safe_distance_m', 'target_reward', 'danger_reward',
                     'gamma', 'k', 'danger_q'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ValueError(f'{name} must be a finite number, got {value!r}')
        for name in ('cell_size_m', 'safe_distance_m', 'target_reward'):
            if getattr(self, name) <= 0:
                raise ValueError(f'{name} must be > 0, got {getattr(self, name)!r}')
        if self.margin_m < 0:
            raise ValueError(f'margin_m must be >= 0, got {self.margin_m!r}')
        if self.danger_reward >= 0:
            raise ValueError(f'danger_reward must be < 0, got {self.danger_reward!r}')
        if not 0 <= self.gamma < 1:
            raise ValueError(f'gamma must be in [0, 1), got {self.gamma!r}')
        if self.k <= 1:
            raise ValueError(f'k must be > 1 (P(a|s) grows with Q), got {self.k!r}')
        for name, allowed in (('collision', COLLISION_OPTIONS), ('off_board', OFF_BOARD_OPTIONS),
                              ('fis_danger_reading', FIS_DANGER_READINGS)):
            if getattr(self, name) not in allowed:
                raise ValueError(f'{name} must be one of {allowed}, got {getattr(self, name)!r}')
        for name in ('max_steps_per_episode', 'stable_episodes'):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f'{name} must be an integer >= 1, got {value!r}')
        if not isinstance(self.fis, FuzzySystem):
            raise ValueError(f'fis must be a FuzzySystem, got {self.fis!r}')

    @classmethod
    def parameter_names(cls) -> list[str]:
        """The scalar fields a node exposes as parameters (everything but the FIS)."""
        return [f.name for f in fields(cls) if f.name != 'fis']
