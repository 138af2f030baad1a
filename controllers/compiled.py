"""The compiled step of :class:`~controllers.composed.PaperController` (``_paper_kernel.c``).

The kernel does one :meth:`PaperController.torques` in C, bit for bit like the Python path, on
the parts' own state (it reads their attributes and writes them back, so the Python objects
stay the controller's only state). It is optional: without a C compiler at install
(``setup.py``) there is none, and every step runs the Python path, which stays the reference.

:func:`build` decides which set-ups the kernel covers, and reads their constants once (at the
controller's reset):

* the observer: :class:`~controllers.observer.KalmanObserver` in the steady-state mode, or none;
* the assistance: :class:`~controllers.assistance.PowerAssist` with a
  :class:`~controllers.assistance.ConstantRatio` or a
  :class:`~controllers.assistance.PhasePlaneRatio`, with or without an
  :class:`~controllers.assistance.AssistSpeedLimit` read from an
  :class:`~controllers.speed.ObserverSpeed` or an :class:`~controllers.speed.EncoderSpeed`;
* up to two compensators, each a :class:`~controllers.gravity.GravityCompensator` in the
  direct form or a :class:`~controllers.lateral.LateralCompensator`; the gate law none or a
  :class:`~controllers.assistance.PhasePlaneRatio`.

These are the exact classes (a subclass may change any method), with none of the methods or
module functions the kernel stands for replaced, every constant a float and every flag a
bool, each part a separate object. Anything else (the time-varying filter, the disturbance
form, a user's compensator) runs the Python path. So does any step the kernel hands back
(``_paper_kernel.c``): a reading that is not finite, the first step, a state value that is not
a float, or any change since the build to a part's configuration (any attribute other than
its stepped state replaced, added or removed, e.g. a part reset on its own or a setting
changed), to one of the classes or to the module functions the Python path calls.
"""

from __future__ import annotations

import inspect

from controllers import assistance as _assistance
from controllers import composed as _composed
from controllers import observer as _observer
from controllers.assistance import AssistSpeedLimit, ConstantRatio, PhasePlaneRatio, PowerAssist
from controllers.gravity import GravityCompensator
from controllers.lateral import LateralCompensator
from controllers.observer import KalmanObserver
from controllers.speed import EncoderSpeed, ObserverSpeed

try:
    from controllers._paper_kernel import PaperKernel
except ImportError:  # built without a C compiler: the Python path runs every step
    PaperKernel = None

#: Whether the kernel was built at install.
AVAILABLE: bool = PaperKernel is not None

# Kinds, as _paper_kernel.c numbers them.
_LAW = {ConstantRatio: 0, PhasePlaneRatio: 1}
_SPEED = {ObserverSpeed: 0, EncoderSpeed: 1}
_COMP = {GravityCompensator: 0, LateralCompensator: 1}

#: The methods the kernel stands for, per class, as they were when this module was imported:
#: a part whose class now has another one (monkeypatched) runs the Python path.
_METHODS = {
    KalmanObserver: ("step_values", "step"),
    PowerAssist: ("torque",),
    ConstantRatio: ("ratio", "max_ratio"),
    PhasePlaneRatio: ("ratio",),
    AssistSpeedLimit: ("factor",),
    ObserverSpeed: ("update",),
    EncoderSpeed: ("update",),
    GravityCompensator: ("torque", "applied", "_back_calculate"),
    LateralCompensator: ("torque", "applied", "_rescale"),
    _composed.PaperController: ("torques",),
}
_ORIGINAL = {cls: {name: inspect.getattr_static(cls, name) for name in names}
             for cls, names in _METHODS.items()}


def _code(attr):
    """The code, defaults and keyword defaults of a function or a property's getter (what an
    in-place reload replaces without changing the function's identity)."""
    fn = attr.fget if isinstance(attr, property) else attr
    return fn.__code__, fn.__defaults__, fn.__kwdefaults__


_ORIGINAL_CODE = {cls: {name: _code(attr) for name, attr in methods.items()}
                  for cls, methods in _ORIGINAL.items()}
#: The module-level functions the Python path calls at every step, as imported (a kernel is
#: not built while one is replaced, and hands back every step once one is).
_FUNCTIONS = ((_composed, "read_signals"), (_composed, "_delivered"),
              (_assistance, "alpha_law"))
_ORIGINAL_FUNCTIONS = tuple(getattr(m, name) for m, name in _FUNCTIONS)
_ORIGINAL_FUNCTION_CODE = tuple(_code(f) for f in _ORIGINAL_FUNCTIONS)


def _replaced(part) -> str:
    """Why ``part`` has a method the kernel would bypass, or ''."""
    cls = type(part)
    for name, original in _ORIGINAL.get(cls, {}).items():
        attr = inspect.getattr_static(cls, name)
        if attr is not original or _code(attr) != _ORIGINAL_CODE[cls][name]:
            return f"{cls.__name__}.{name} was replaced"
    inst = getattr(part, "__dict__", {})
    for name in inst:
        for base in cls.__mro__:
            attr = base.__dict__.get(name)
            if attr is not None and (callable(attr) or isinstance(attr, property)):
                return f"{cls.__name__} instance has its own {name}"
    return ""


class _UnsupportedError(Exception):
    """A set-up the kernel does not cover (the message says why)."""


def _float(value, what: str) -> float:
    if type(value) is not float:
        raise _UnsupportedError(f"{what} is {value!r}, not a float")
    return value


def _floats(values, what: str, n: int) -> tuple[float, ...]:
    if type(values) is not tuple or len(values) != n:
        raise _UnsupportedError(f"{what} is not a tuple of {n} floats")
    for i, v in enumerate(values):
        _float(v, f"{what}[{i}]")
    return values


def _flag(value, what: str) -> int:
    if type(value) is not bool:
        raise _UnsupportedError(f"{what} is {value!r}, not a bool")
    return int(value)


def _check(part, classes) -> None:
    if type(part) not in classes:
        raise _UnsupportedError(f"{type(part).__name__} is not one of "
                           + ", ".join(c.__name__ for c in classes))
    why = _replaced(part)
    if why:
        raise _UnsupportedError(why)


def _configuration(ctrl) -> tuple[tuple, tuple, tuple, dict]:
    """(parts, watched configuration objects, (object, method names) of the classes checked,
    config) for :class:`PaperKernel`, or raise :class:`_UnsupportedError`."""
    if type(ctrl) is not _composed.PaperController:
        raise _UnsupportedError(f"{type(ctrl).__name__} is not PaperController")
    why = _replaced(ctrl)
    if why:
        raise _UnsupportedError(why)
    if ctrl._chair is None:
        raise _UnsupportedError("the controller was not reset")
    for (module, name), original, code in zip(_FUNCTIONS, _ORIGINAL_FUNCTIONS,
                                              _ORIGINAL_FUNCTION_CODE, strict=True):
        if getattr(module, name) is not original or _code(original) != code:
            raise _UnsupportedError(f"{module.__name__}.{name} was replaced")
    cfg: dict = {"peak": _float(ctrl._peak, "peak motor torque")}
    cfg["gate_on"] = _flag(ctrl.gate_compensators, "gate_compensators")

    obs = ctrl.observer
    cfg["has_observer"] = int(obs is not None)
    if obs is not None:
        _check(obs, (KalmanObserver,))
        if obs._mean_coef is None:
            raise _UnsupportedError("the observer's time-varying filter (filterpy)")
        cfg["mean_coef"] = _floats(obs._mean_coef, "observer coefficients", 15)
        cfg["mean_gain"] = _floats(obs._mean_gain, "observer gain", 18)
        cfg["diff_coef"] = _floats(obs._diff_coef, "differential coefficients", 6)
        cfg["diff_gain"] = _floats(obs._diff_gain, "differential gain", 3)

    pa = ctrl.assistance
    _check(pa, (PowerAssist,))
    law = pa.law
    _check(law, tuple(_LAW))
    cfg["law"] = _LAW[type(law)]
    cfg["lag"] = _floats(pa._lag, "lag coefficients", 5)
    cfg["monotone"] = _flag(pa._monotone, "monotone_fade")
    if pa._has_safety is not hasattr(law, "safety"):
        raise _UnsupportedError("the assistance's law changed")
    cfg["has_safety"] = int(pa._has_safety)
    cfg["top"] = _float(pa._top, "the law's largest ratio")
    if type(law) is PhasePlaneRatio:
        cfg["law_theta_tip"] = _float(law.theta_tip, "θtip")
        cfg["law_beta"] = _float(law._beta, "β")
        cfg["law_alpha_max"] = _float(law._alpha_max, "α_max")
    else:
        cfg["const_alpha"] = _float(law.alpha, "α")
    gate_law = ctrl.gate_law
    cfg["has_gate_law"] = int(gate_law is not None)
    if gate_law is not None:
        _check(gate_law, (PhasePlaneRatio,))
        cfg["gate_theta_tip"] = _float(gate_law.theta_tip, "gate θtip")
        cfg["gate_beta"] = _float(gate_law._beta, "gate β")

    limit = pa.speed_limit
    if ctrl._limited is not (limit is not None):
        raise _UnsupportedError("the speed limit changed after construction")
    cfg["has_limit"] = int(limit is not None)
    speed = ctrl.speed
    cfg["speed"] = 0
    if limit is not None:
        _check(limit, (AssistSpeedLimit,))
        cfg["limit_lo"] = _float(limit.full_assist_below_m_s, "full_assist_below_m_s")
        cfg["limit_hi"] = _float(limit.no_assist_above_m_s, "no_assist_above_m_s")
        _check(speed, tuple(_SPEED))
        cfg["speed"] = _SPEED[type(speed)]
        if type(speed) is ObserverSpeed and obs is None:
            raise _UnsupportedError("ObserverSpeed without an observer")
        cfg["radius"] = _float(speed._radius, "wheel radius")
        if type(speed) is EncoderSpeed:
            cfg["enc_a"] = _float(speed._a, "encoder filter pole")
            cfg["enc_dt"] = _float(speed._dt, "encoder filter period")

    comps = ctrl.compensators
    if len(comps) > 2:
        raise _UnsupportedError("more than two compensators")
    cfg["n_comp"] = len(comps)
    for i, c in enumerate(comps):
        _check(c, tuple(_COMP))
        key = f"comp{i}_"
        cfg[key + "kind"] = _COMP[type(c)]
        cfg[key + "speed_cut"] = int(bool(ctrl._speed_cut[i]))  # read as Python's `if` does
        hook = ctrl._applied[i]
        if (getattr(hook, "__self__", None) is not c
                or getattr(hook, "__func__", None) is not _ORIGINAL[type(c)]["applied"]
                or bool(ctrl._speed_cut[i]) != bool(getattr(c, "reports_speed_limit", True))):
            raise _UnsupportedError(f"compensator {i}'s hooks are not its own (compensators "
                                    "replaced after construction?)")
        cfg[key + "pn"] = _floats(c._pn, f"compensator {i} nominal model", 4)
        cfg[key + "bd"] = _float(c._bd, f"compensator {i} damping")
        cfg[key + "kd"] = _float(c._kd, f"compensator {i} stiffness")
        cfg[key + "peak"] = _float(c._peak, f"compensator {i} peak")
        if type(c) is GravityCompensator:
            if not c._direct:
                raise _UnsupportedError("the gravity compensator's disturbance form")
            cfg[key + "anti_windup"] = _flag(c.params.anti_windup, "anti_windup")
            cfg[key + "jd"] = _float(c._jd, "Jd")
            cfg[key + "lim"] = _float(c._limit, "gravity limit")
            cfg[key + "d_pole"] = _float(c._d_pole, "derivative pole")
            cfg[key + "d_span"] = _float(c._d_span, "derivative span")
            cfg[key + "d_gain"] = _float(c._d_gain, "derivative gain")
        else:
            cfg[key + "anti_windup"] = _flag(c.anti_windup, "anti_windup")
            cfg[key + "deadband"] = _float(c._deadband, "lateral deadband")
    if not ctrl._limited:
        speed = None  # not read without a limit
    parts = (ctrl, obs, pa, law, gate_law, speed, *comps, *(None,) * (2 - len(comps)))
    present = [p for p in parts if p is not None]
    if len({id(p) for p in present}) != len(present) or len(
            {id(getattr(p, "__dict__", None)) for p in present}) != len(present):
        raise _UnsupportedError("one object is two parts (e.g. a compensator listed twice)")
    # configuration objects the Python path reads at every step: walked as parts without state
    watched = tuple(o for o in (law if type(law) is ConstantRatio else None, limit,
                                *(c.params for c in comps if type(c) is GravityCompensator))
                    if o is not None)
    checked = list(present)
    for o in watched:  # the watched objects' classes too (a property added over a field)
        if all(o is not c for c in checked):
            checked.append(o)
    types = tuple((o, _METHODS.get(type(o), ())) for o in checked)
    return parts, watched, types, cfg


def unsupported(ctrl) -> str:
    """Why the kernel cannot run ``ctrl`` (a reset PaperController), or '' when it can."""
    if not AVAILABLE:
        return "the controller kernel was not built (no C compiler at install)"
    try:
        _configuration(ctrl)
    except _UnsupportedError as err:
        return str(err)
    return ""


def build(ctrl):
    """A :class:`PaperKernel` for ``ctrl`` (reset), or None where it does not cover its set-up."""
    if not AVAILABLE:
        return None
    try:
        parts, watched, types, cfg = _configuration(ctrl)
    except _UnsupportedError:
        return None
    return PaperKernel(parts, watched, types, _functions(), cfg, _composed._NAN,
                       _observer._ALL_VALID)


def _functions() -> tuple:
    """(module dict, name, function) of the module functions the kernel checks."""
    return tuple((vars(module), name, original) for (module, name), original
                 in zip(_FUNCTIONS, _ORIGINAL_FUNCTIONS, strict=True))
