"""The default reward of ``WheelchairSlope-v0``: progress minus rider effort, tip penalty."""

from __future__ import annotations

from dataclasses import dataclass

from wheelchair_core.errors import check_number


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
        for name, high in (("progress_weight", 1e3), ("effort_weight", 1e3),
                           ("tip_penalty", 1e6)):
            value = check_number(f"reward.{name}", getattr(self, name), 0.0, high)
            object.__setattr__(self, name, value)  # a float: integer weights gave int terms
