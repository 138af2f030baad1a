"""The default reward of ``WheelchairSlope-v0``: progress minus rider effort, tip penalty."""

from __future__ import annotations

from dataclasses import dataclass

from wheelchair_env.errors import check_range


@dataclass(frozen=True)
class RewardConfig:
    """Weights of the default reward (all terms reported in ``info`` as ``reward_*``).

    reward = progress_weight·Δdistance − effort_weight·rider_work − tip_penalty·[tipped]

    Attributes:
        progress_weight: per metre travelled along the path (+ forward), 1/m. Default 1.0.
        effort_weight: per joule of positive rider work on the hand rims, 1/J. Default 0.01:
            level propulsion at 1 m/s costs the rider about 30-60 W (van der Woude et al. 2001),
            i.e. 0.3-0.6 reward per second against 1.0 per second of progress.
        tip_penalty: charged once, on the step the chair tips. Default 100.
    """

    progress_weight: float = 1.0
    effort_weight: float = 0.01
    tip_penalty: float = 100.0

    def __post_init__(self) -> None:
        check_range("reward.progress_weight", self.progress_weight, 0.0, 1e3)
        check_range("reward.effort_weight", self.effort_weight, 0.0, 1e3)
        check_range("reward.tip_penalty", self.tip_penalty, 0.0, 1e6)
