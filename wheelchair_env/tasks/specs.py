"""The six benchmark tasks as data (pure: no MuJoCo import, so registration stays cheap).

A :class:`TaskSpec` fixes the terrain, the scripted rider, the reward terms, the success test,
the episode length and the randomisation; :mod:`wheelchair_env.tasks.task_env` turns one into
an env. Task variants are made by changing a spec (``dataclasses.replace``), not by subclassing.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from wheelchair_core.errors import ConfigError, check_range
from wheelchair_env.push import NoPush, PushModel, PushStrokes
from wheelchair_env.tasks.episode_stats import SuccessCriteria
from wheelchair_env.tasks.randomization import Randomization
from wheelchair_env.tasks.rewards import (
    Creep,
    Heading,
    MotorEffort,
    Overspeed,
    Progress,
    RewardTerm,
    RiderEffort,
    Rollback,
    Tip,
)

CONTROL_HZ = 1000
"""Control rate of every task, Hz (the env default; power-assist units run at about 1 kHz)."""

RAMP_1_12_DEG = math.degrees(math.atan(1.0 / 12.0))
"""1:12, the steepest ramp ADA 405.2 / ISO 21542 allow, degrees (≈ 4.76°)."""

HARD_PUSH_NM = 30.0
"""Peak hand-rim torque of a hard push, N·m per wheel: above level propulsion (10-25 N·m) and
below start-up/ramp peaks (40+ N·m) (Boninger et al. 2002; Vanlandewijck et al. 2001). Without
assistance it does not climb a 1:12 ramp (mean torque 2·30·0.4·2/π ≈ 15 N·m < m g R sin γ ≈
25 N·m), so the assistance is what the benchmark measures."""

COURSE_PUSH_NM = 25.0
"""Peak hand-rim torque on the mixed course, N·m per wheel: a firm everyday push."""


@dataclass(frozen=True)
class TaskSpec:
    """One benchmark task.

    Attributes:
        env_id: the registered id, e.g. ``"WheelchairHillClimb-v0"``.
        summary: one line for tables.
        terrain: terrain preset name (``wheelchair_env.terrain.PRESETS``).
        terrain_params: preset parameters (a mapping; stored as sorted ``(name, value)`` pairs
            so the spec stays immutable and picklable; ``dict(spec.terrain_params)`` gives it
            back).
        push: the scripted rider (its ``phase_s`` is randomised when it is a PushStrokes).
        reward_terms: the additive terms; ``reward = Σ terms``.
        success: when an episode counts as a success.
        episode_s: episode length, s (``max_episode_steps = episode_s · CONTROL_HZ``).
        finish_distance_m: terminate once this far along the path, m; None: run until tipped
            or truncated. Whether that is a success is up to ``success`` alone (the registered
            Course finishes and succeeds at the same 12.5 m).
        randomization: the starting-state ranges.
    """

    env_id: str
    summary: str
    terrain: str
    terrain_params: Mapping[str, Any] | tuple[tuple[str, Any], ...]
    push: PushModel
    reward_terms: tuple[RewardTerm, ...]
    success: SuccessCriteria
    episode_s: float
    finish_distance_m: float | None = None
    randomization: Randomization = field(default_factory=Randomization)

    def __post_init__(self) -> None:
        object.__setattr__(self, "terrain_params", tuple(sorted(dict(self.terrain_params).items())))
        object.__setattr__(self, "reward_terms", tuple(self.reward_terms))
        names = [t.name for t in self.reward_terms]
        if not names or len(set(names)) != len(names):
            raise ConfigError("reward_terms", names, "at least one term, names unique")
        check_range("episode_s", self.episode_s, 0.0, 600.0, "s", low_inclusive=False)
        if self.finish_distance_m is not None:
            check_range("finish_distance_m", self.finish_distance_m, 0.0, 1e3, "m",
                        low_inclusive=False)

    @property
    def max_episode_steps(self) -> int:
        """Episode length in control steps."""
        return round(self.episode_s * CONTROL_HZ)


TASKS: Mapping[str, TaskSpec] = MappingProxyType({s.env_id: s for s in (
    TaskSpec(
        env_id="WheelchairTipOver-v0",
        summary="hard pushes on level ground and up a 5 cm step: progress without tipping",
        terrain="step", terrain_params={"height_m": 0.05, "approach_m": 1.0},
        push=PushStrokes(peak_torque_nm=HARD_PUSH_NM),
        reward_terms=(Progress(), Tip()),
        success=SuccessCriteria(min_distance_m=1.5),
        episode_s=8.0,
    ),
    TaskSpec(
        env_id="WheelchairHillClimb-v0",
        summary="up a 1:12 ramp, hard pushes: climb with little rider effort, no roll-back",
        terrain="ramp", terrain_params={"angle_deg": RAMP_1_12_DEG},
        push=PushStrokes(peak_torque_nm=HARD_PUSH_NM),
        reward_terms=(Progress(), RiderEffort(), Rollback(), Tip()),
        success=SuccessCriteria(min_distance_m=5.0, max_rollback_m=0.5),
        episode_s=15.0,
    ),
    TaskSpec(
        env_id="WheelchairHoldOnHill-v0",
        summary="no push on a 1:12 ramp: minimal creep with bounded motor effort",
        terrain="ramp", terrain_params={"angle_deg": RAMP_1_12_DEG},
        push=NoPush(),
        reward_terms=(Creep(), MotorEffort(), Tip()),
        success=SuccessCriteria(max_abs_distance_m=0.5),
        episode_s=10.0,
    ),
    TaskSpec(
        env_id="WheelchairDescent-v0",
        summary="down a 1:12 ramp, no push: keep the speed safe (≤ 1.5 m/s), not parked",
        terrain="ramp", terrain_params={"angle_deg": -RAMP_1_12_DEG},
        push=NoPush(),
        reward_terms=(Progress(), Overspeed(), Tip()),
        # 1 m in 10 s only rules out holding the chair still; the task is the speed limit.
        success=SuccessCriteria(min_distance_m=1.0, max_speed_m_s=1.5),
        episode_s=10.0,
    ),
    TaskSpec(
        env_id="WheelchairCrossSlope-v0",
        summary="straight along a 2° cross slope, even pushes: minimal heading drift",
        terrain="cross_slope", terrain_params={"angle_deg": 2.0},
        push=PushStrokes(),
        reward_terms=(Progress(), Heading(), Tip()),
        success=SuccessCriteria(min_distance_m=3.0, max_abs_heading_drift_rad=0.05),
        episode_s=10.0,
    ),
    TaskSpec(
        env_id="WheelchairCourse-v0",
        summary="the mixed course (ramp, landing, 5 cm step down, cross slope) to 12.5 m",
        terrain="course", terrain_params={},
        push=PushStrokes(peak_torque_nm=COURSE_PUSH_NM),
        reward_terms=(Progress(), RiderEffort(), Rollback(), Overspeed(), Heading(weight=1.0),
                      Tip()),
        success=SuccessCriteria(min_distance_m=12.5),
        episode_s=30.0,
        finish_distance_m=12.5,
    ),
)})
"""Every task by id, in leaderboard order."""

TASK_IDS: tuple[str, ...] = tuple(TASKS)
"""The registered task ids."""


def get_task(env_id: str) -> TaskSpec:
    """The spec of a task id; raises :class:`ConfigError` listing the ids otherwise."""
    if env_id not in TASKS:
        raise ConfigError("task", env_id, "one of " + ", ".join(TASK_IDS))
    return TASKS[env_id]
