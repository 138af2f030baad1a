"""The six registered benchmark tasks (entry points of ``register_tasks``).

Each class only names its spec; its Gymnasium-style docstring (Description, Action Space,
Observation Space, Rewards, Starting State, Episode End, Arguments, Version History) is built
from the spec by :func:`_task_doc`, so the docs cannot drift from what the task does.
"""

from __future__ import annotations

import math

from wheelchair_env.push import NoPush, PushStrokes
from wheelchair_env.tasks.specs import CONTROL_HZ, TaskSpec, get_task
from wheelchair_env.tasks.task_env import WheelchairTaskEnv
from wheelchair_env.vector_env import WheelchairTaskVectorEnv

_SPACES = """
    ## Action Space
    ``Box(-1, 1, (2,), float32)``: left and right hub-motor torque as a fraction of
    ``env.unwrapped.chair.peak_motor_torque_nm`` (N·m, + forward), as in ``WheelchairSlope-v0``.

    ## Observation Space
    ``Dict`` of measurements (noisy, quantised; never ground truth), as in ``WheelchairSlope-v0``:
    ``encoder`` (2,) rad, wheel angle relative to the frame; ``gyro`` (3,) rad/s, frame axes
    (ωp = −gyro[1], + nose-up); ``accelerometer`` (3,) m/s²; ``pushrim_torque`` (2,) N·m,
    + forward. Wrap in ``gymnasium.wrappers.FlattenObservation`` for a ``Box(10,)``.
"""

def _start_text(spec: TaskSpec) -> str:
    r = spec.randomization
    n = r.nominal_rider
    strokes = isinstance(spec.push, PushStrokes)
    stroke = (f" the first push stroke delayed by U(0, {r.push_phase_fraction:g}) stroke "
              "periods;") if strokes else ""
    phase_option = " ``push_phase_s``," if strokes else ""
    return f"""
    ## Starting State
    The chair stands on the terrain at path coordinate 0, settled 0.3 s with brakes on, then
    released (the env's start: with no rolling start the first observation is of the parked
    chair, released after it). From the seed (``env.np_random``), uniform, half-widths scaled
    by ``reset_noise_scale``: rider mass {n.mass_kg:g} ± {r.rider_mass_kg:g} kg (inertia ∝
    mass), rider CoM {n.com_forward_m:g} ± {r.rider_com_forward_m:g} m ahead of and
    {n.com_height_m:g} ± {r.rider_com_height_m:g} m above the axle;{stroke} rolling at ±
    {r.initial_speed_m_s:g} m/s; heading ± {math.degrees(r.initial_heading_rad):g}° about the
    surface normal. ``env.unwrapped.chair`` is the drawn chair after ``reset``.
    ``reset_noise_scale=0``: the exact nominal start. ``reset(options=...)`` may fix any part:
    ``rider`` (RiderConfig),{phase_option} ``initial_speed_m_s``, ``initial_heading_rad``; a
    refused option changes nothing.
"""


_ARGS = """
    ## Arguments
    | Parameter         | Type             | Default   | Description                          |
    |-------------------|------------------|-----------|--------------------------------------|
    | reset_noise_scale | float            | 1.0       | scales the start randomisation, [0,1]|
    | randomization     | Randomization    | None      | other ranges (None: the task's)      |
    | sensors           | str, SensorConfig| "default" | "ideal" turns sensor noise off       |
    | chair             | ChairConfig      | None      | another chair (the rider is drawn)   |
    | render_mode       | str              | None      | "rgb_array" or "human"               |
    | width, height     | int              | 640, 480  | rgb_array image size, pixels         |
    ``gymnasium.make(id, max_episode_steps=N)`` shortens an episode.

    ## Version History
    * v0: initial version.
"""


def _push_text(spec: TaskSpec) -> str:
    push = spec.push
    if isinstance(push, NoPush):
        return "no push (the rider's hands stay off the rims)"
    if isinstance(push, PushStrokes):
        return (f"scripted strokes, {push.peak_torque_nm:g} N·m peak per wheel, "
                f"{push.cadence_hz:g} Hz, {push.push_fraction:.0%} of each cycle, from "
                f"{push.start_s:g} s")
    return repr(push)


def _task_doc(spec: TaskSpec, description: str) -> str:
    rows = "\n".join(
        f"    | ``reward_{t.name}`` | {t.__doc__.strip().splitlines()[0]} | {t!r} |"
        for t in spec.reward_terms
    )
    crit = ", ".join(f"{k} = {v:g}" for k, v in vars(spec.success).items() if v is not None)
    finish = (f", or (a success) once {spec.finish_distance_m:g} m along the path"
              if spec.finish_distance_m is not None else "")
    params = ", ".join(f"{k}={v:g}" for k, v in spec.terrain_params)
    return f"""``{spec.env_id}``: {spec.summary}.

    ## Description
    {description.strip()}

    Terrain: preset ``{spec.terrain}`` ({params or "defaults"}). Rider: {_push_text(spec)}.
    Control at {CONTROL_HZ} Hz.
{_SPACES}
    ## Rewards
    ``reward`` is the sum of these terms, each in ``info`` under its key (dimensionless):

    | key | term | parameters |
    |-----|------|------------|
{rows}

    ``info["is_success"]``: not tipped and {crit or "nothing more"} (scenario metric names).
{_start_text(spec)}
    ## Episode End
    ``terminated`` when the chair falls (the env's test: pitch past θtip backwards, or the
    backrest, footrest or rider's head on the ground, as in a fall forwards) or on a MuJoCo
    warning{finish}; a step that ends on a MuJoCo warning credits no progress, no rider effort
    and no success (MuJoCo has reset the state it reports). Truncated after
    {spec.max_episode_steps} steps ({spec.episode_s:g} s at {CONTROL_HZ} Hz), and when the rear
    axle leaves the built terrain (``info["off_terrain"]``; more than 10 m behind the start
    where the terrain ends there).
{_ARGS}"""


class TipOverEnv(WheelchairTaskEnv):
    def __init__(self, **kwargs) -> None:
        super().__init__(get_task("WheelchairTipOver-v0"), **kwargs)


class HillClimbEnv(WheelchairTaskEnv):
    def __init__(self, **kwargs) -> None:
        super().__init__(get_task("WheelchairHillClimb-v0"), **kwargs)


class HoldOnHillEnv(WheelchairTaskEnv):
    def __init__(self, **kwargs) -> None:
        super().__init__(get_task("WheelchairHoldOnHill-v0"), **kwargs)


class DescentEnv(WheelchairTaskEnv):
    def __init__(self, **kwargs) -> None:
        super().__init__(get_task("WheelchairDescent-v0"), **kwargs)


class CrossSlopeEnv(WheelchairTaskEnv):
    def __init__(self, **kwargs) -> None:
        super().__init__(get_task("WheelchairCrossSlope-v0"), **kwargs)


class CourseEnv(WheelchairTaskEnv):
    def __init__(self, **kwargs) -> None:
        super().__init__(get_task("WheelchairCourse-v0"), **kwargs)


TipOverEnv.__doc__ = _task_doc(get_task("WheelchairTipOver-v0"), """
    Hard pushes (SPEC §1 problem 1): every stroke's reaction pitches the frame nose-up, and
    assistance multiplies it. The chair first crosses 1 m of level ground, then climbs a 5 cm
    step (casters must lift). Assistance that ignores pitch tips the chair over backwards, and
    a light rider with a rearward CoM (drawn at the ends of the ranges) can tip it with the
    scripted strokes alone: the controller must then brake, not only withhold assistance. The
    paper's α law (SPEC §4) is what this task measures.
""")
HillClimbEnv.__doc__ = _task_doc(get_task("WheelchairHillClimb-v0"), """
    Up a 1:12 ramp (the steepest ADA/ISO ramp) from a standstill on it. The unassisted rider
    cannot climb it (the mean push torque is below gravity's pull) and rolls back between
    strokes; the controller should carry the chair up while the rider works little (SPEC §5).
""")
HoldOnHillEnv.__doc__ = _task_doc(get_task("WheelchairHoldOnHill-v0"), """
    On a 1:12 ramp with the hands off the rims: without help the chair rolls back downhill.
    Minimal creep with bounded motor effort: the paper's gravity compensator (no stiffness)
    creeps at d/(B + Bd); a stiffness term or brake-like control holds still (SPEC §5).
""")
DescentEnv.__doc__ = _task_doc(get_task("WheelchairDescent-v0"), """
    Facing down a 1:12 ramp, hands off: gravity accelerates the chair to several m/s unless the
    motors brake. The speed should stay below 1.5 m/s while the chair still moves on (at least
    1 m in 10 s: not held still), as the paper's gravity compensator does going down (SPEC §5,
    Fig. 16: it creeps at d/(B + Bd)).
""")
CrossSlopeEnv.__doc__ = _task_doc(get_task("WheelchairCrossSlope-v0"), """
    Along a 2° cross slope (right side lower) with equal pushes on both rims: a rear-drive chair
    with front casters turns downhill. The heading should stay on the start heading — the
    lateral compensation the paper proposes but never validates (SPEC §6).
""")
CourseEnv.__doc__ = _task_doc(get_task("WheelchairCourse-v0"), """
    The mixed course: 2 m flat, 3 m up a 6° ramp, 2 m landing, a 5 cm step down, 1.5 m flat,
    3 m of 2° cross slope, then flat to the finish at 12.5 m. Every problem of the paper in one
    run: climb without roll-back, no tipping at the step, no overspeed, a straight heading.
""")

class TipOverEnvVector(WheelchairTaskVectorEnv):
    """``WheelchairTipOver-v0`` as a native vector env of N chairs (its
    ``vector_entry_point``); see
    :class:`~wheelchair_env.vector_env.WheelchairTaskVectorEnv`."""

    def __init__(self, num_envs: int = 1, **kwargs) -> None:
        super().__init__(get_task("WheelchairTipOver-v0"), num_envs, **kwargs)


class HillClimbEnvVector(WheelchairTaskVectorEnv):
    """``WheelchairHillClimb-v0`` as a native vector env of N chairs (its
    ``vector_entry_point``); see
    :class:`~wheelchair_env.vector_env.WheelchairTaskVectorEnv`."""

    def __init__(self, num_envs: int = 1, **kwargs) -> None:
        super().__init__(get_task("WheelchairHillClimb-v0"), num_envs, **kwargs)


class HoldOnHillEnvVector(WheelchairTaskVectorEnv):
    """``WheelchairHoldOnHill-v0`` as a native vector env of N chairs (its
    ``vector_entry_point``); see
    :class:`~wheelchair_env.vector_env.WheelchairTaskVectorEnv`."""

    def __init__(self, num_envs: int = 1, **kwargs) -> None:
        super().__init__(get_task("WheelchairHoldOnHill-v0"), num_envs, **kwargs)


class DescentEnvVector(WheelchairTaskVectorEnv):
    """``WheelchairDescent-v0`` as a native vector env of N chairs (its
    ``vector_entry_point``); see
    :class:`~wheelchair_env.vector_env.WheelchairTaskVectorEnv`."""

    def __init__(self, num_envs: int = 1, **kwargs) -> None:
        super().__init__(get_task("WheelchairDescent-v0"), num_envs, **kwargs)


class CrossSlopeEnvVector(WheelchairTaskVectorEnv):
    """``WheelchairCrossSlope-v0`` as a native vector env of N chairs (its
    ``vector_entry_point``); see
    :class:`~wheelchair_env.vector_env.WheelchairTaskVectorEnv`."""

    def __init__(self, num_envs: int = 1, **kwargs) -> None:
        super().__init__(get_task("WheelchairCrossSlope-v0"), num_envs, **kwargs)


class CourseEnvVector(WheelchairTaskVectorEnv):
    """``WheelchairCourse-v0`` as a native vector env of N chairs (its
    ``vector_entry_point``); see
    :class:`~wheelchair_env.vector_env.WheelchairTaskVectorEnv`."""

    def __init__(self, num_envs: int = 1, **kwargs) -> None:
        super().__init__(get_task("WheelchairCourse-v0"), num_envs, **kwargs)


TASK_CLASSES: dict[str, type[WheelchairTaskEnv]] = {
    "WheelchairTipOver-v0": TipOverEnv,
    "WheelchairHillClimb-v0": HillClimbEnv,
    "WheelchairHoldOnHill-v0": HoldOnHillEnv,
    "WheelchairDescent-v0": DescentEnv,
    "WheelchairCrossSlope-v0": CrossSlopeEnv,
    "WheelchairCourse-v0": CourseEnv,
}
"""Task id → class (the registered entry points)."""
