"""Controllers for the power-assisted wheelchair (Oh, Hata, Hori, ACC 2005; SPEC §3-§6).

Never imports MuJoCo: a controller sees the observation, the control period and the chair
summary. Entry points: :func:`make_controller`, :func:`as_policy`, :class:`PaperController`.
"""

from controllers.base import Controller, ControllerRecord
from controllers.composed import PaperController
from controllers.factory import CONTROLLERS, PARAMETERS, make_controller
from controllers.policy import as_policy

__all__ = ["CONTROLLERS", "PARAMETERS", "Controller", "ControllerRecord", "PaperController",
           "as_policy", "make_controller"]
