"""Named controllers: ``none``, ``conventional`` and ``paper`` (SPEC §3-§6).

>>> ctrl = make_controller("paper", chair, dt=0.001, beta=0.5)
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import fields

from controllers.assistance import (
    AssistSpeedLimit,
    ConstantRatio,
    LagParams,
    PhasePlaneRatio,
    PhasePlaneRatioParams,
    PowerAssist,
)
from controllers.composed import PaperController
from controllers.gravity import GravityCompensator, GravityParams
from controllers.lateral import LateralCompensator, LateralParams
from controllers.observer import KalmanObserver, KalmanTuning, ObserverParams
from controllers.speed import EncoderSpeed, EncoderSpeedParams
from wheelchair_core.errors import ConfigError, check_choice


def _field_names(cls) -> tuple[str, ...]:
    return tuple(f.name for f in fields(cls))


# The dataclass fields each part takes, so a new field is accepted (and listed) by itself.
_LATERAL = tuple("lateral_" + n for n in _field_names(LateralParams))
_LAG = _field_names(LagParams)
_SPEED = ("speed_limit", *_field_names(AssistSpeedLimit))
_GRAVITY = _field_names(GravityParams)

#: The parameters each named controller accepts (``make_controller(name, **params)``).
PARAMETERS: Mapping[str, frozenset[str]] = {
    "none": frozenset(),
    "conventional": frozenset({"alpha", *_LAG, *_SPEED, "encoder_speed_cutoff_hz"}),
    "paper": frozenset({"alpha_max", "beta", *_LAG, *_SPEED, *_GRAVITY, *_LATERAL, "gravity",
                        "lateral", "encoder_form", "mode", "tuning", "law",
                        "gate_compensators"}),
}


def _split(params: Mapping, allowed: frozenset[str], name: str) -> None:
    unknown = sorted(set(params) - allowed)
    if unknown:
        raise ConfigError(f"{name}.{unknown[0]}", params[unknown[0]],
                          "parameters " + ", ".join(sorted(allowed)))


def _pick(params: Mapping, keys) -> dict:
    return {k: params[k] for k in keys if k in params}


def _flag(params: Mapping, name: str) -> bool:
    """The on/off parameter ``name`` (default True), refused unless a bool: a string such as
    ``"False"`` is truthy and would switch the part on."""
    on = params.get(name, True)
    if not isinstance(on, bool):
        raise ConfigError(f"paper.{name}", on, "True or False")
    return on


def _speed_limit(params: Mapping) -> AssistSpeedLimit | None:
    """The unit's :class:`AssistSpeedLimit` (on unless ``speed_limit=False``)."""
    on = params.get("speed_limit", True)
    if not isinstance(on, bool):
        raise ConfigError("speed_limit", on, "True or False")
    if not on:
        return None
    return AssistSpeedLimit(**_pick(params, _field_names(AssistSpeedLimit)))


def _none(**params) -> PaperController:
    _split(params, PARAMETERS["none"], "none")
    return PaperController(None, PowerAssist(ConstantRatio(0.0)))


def _conventional(**params) -> PaperController:
    """Eq. 8 with constant α and the unit's speed limit.

    params: alpha; rise/fall time constants, switch_deadband_nm, monotone_fade; speed_limit
    (bool, default True), full_assist_below_m_s, no_assist_above_m_s; encoder_speed_cutoff_hz
    (the filter of the encoder speed the limit reads, :class:`EncoderSpeedParams`).
    """
    _split(params, PARAMETERS["conventional"], "conventional")
    law = ConstantRatio(**_pick(params, ("alpha",)))
    cutoff = {"cutoff_hz": params["encoder_speed_cutoff_hz"]} \
        if "encoder_speed_cutoff_hz" in params else {}
    speed = EncoderSpeed(EncoderSpeedParams(**cutoff))
    return PaperController(None, PowerAssist(law, LagParams(**_pick(params, _LAG)),
                                             _speed_limit(params)), speed=speed)


def _paper(**params) -> PaperController:
    """Observer + α law + gravity + lateral.

    params: alpha_max, beta; rise/fall time constants, switch_deadband_nm, monotone_fade;
    speed_limit (bool, default True: :class:`AssistSpeedLimit` read from R·ω̂f),
    full_assist_below_m_s, no_assist_above_m_s; the GravityParams fields;
    lateral_stiffness_nm_rad, lateral_damping_nms, lateral_reference_deadband_nm,
    lateral_nominal_damping_nms;
    gravity, lateral (bool, default True); encoder_form, mode; tuning (a KalmanTuning);
    law ("phase_plane" default, or "constant" with ``alpha_max`` as the constant α);
    gate_compensators (bool, default True: forward compensation scaled by α/α_max, see
    :mod:`controllers.composed`).
    """
    _split(params, PARAMETERS["paper"], "paper")
    law_name = params.get("law", "phase_plane")
    check_choice("paper.law", law_name, ("phase_plane", "constant"))
    ratio = PhasePlaneRatioParams(**_pick(params, ("alpha_max", "beta")))
    law = PhasePlaneRatio(ratio) if law_name == "phase_plane" else ConstantRatio(ratio.alpha_max)
    tuning = params.get("tuning", KalmanTuning())
    if not isinstance(tuning, KalmanTuning):
        raise ConfigError("paper.tuning", tuning, "a KalmanTuning")
    obs = KalmanObserver(ObserverParams(tuning=tuning,
                                        **_pick(params, ("encoder_form", "mode"))))
    comps = []
    gravity, lateral = _flag(params, "gravity"), _flag(params, "lateral")
    gate_compensators = _flag(params, "gate_compensators")
    if gravity:
        comps.append(GravityCompensator(GravityParams(**_pick(params, _GRAVITY))))
    if lateral:
        lat = {k[len("lateral_"):]: params[k] for k in _LATERAL if k in params}
        comps.append(LateralCompensator(LateralParams(**lat),
                                        anti_windup=params.get("anti_windup", True)))
    assist = PowerAssist(law, LagParams(**_pick(params, _LAG)), _speed_limit(params))
    gate_law = PhasePlaneRatio(ratio) if law_name == "constant" else None
    return PaperController(obs, assist, comps, gate_compensators=gate_compensators,
                           gate_law=gate_law)


CONTROLLERS: Mapping[str, Callable[..., PaperController]] = {
    "none": _none, "conventional": _conventional, "paper": _paper}


def make_controller(name: str, chair=None, dt: float | None = None, **params) -> PaperController:
    """Build a named controller; reset it when ``chair`` and ``dt`` are both given.

    The controller works on one chair or a batch (:class:`~controllers.base.Controller`); it is
    reset with whatever ``chair`` is, and may be reset later with another chair or batch.

    Args:
        name: ``"none"`` (no assistance), ``"conventional"`` (eq. 8, constant α, ignores slope and
            pitch) or ``"paper"`` (observer + α law + gravity + lateral compensation).
        chair: optional ChairSummary, or a sequence of N (a batch; chairs may differ).
        dt: control period, s (needed with ``chair``).
        **params: tuning of the named controller (see each factory); unknown names raise
            :class:`ConfigError` listing the allowed ones.
    """
    check_choice("controller", name, tuple(CONTROLLERS))
    ctrl = CONTROLLERS[name](**params)
    if chair is not None:
        if dt is None:
            raise ConfigError("dt", dt, "the control period in s when chair is given")
        ctrl.reset(chair, dt)
    return ctrl
