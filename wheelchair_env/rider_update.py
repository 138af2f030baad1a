"""Change the rider of a compiled chair in place (no recompilation), exactly as a rebuild would.

Rider mass, CoM and inertia are model parameters. :func:`wheelchair_env.chair_model.
build_chair_spec` writes them into the spec (rider body position = its CoM, explicit diagonal
inertia at the body origin); here the same numbers are written into ``model.body_pos``,
``body_mass`` and ``body_inertia`` and ``mujoco.mj_setConst`` recomputes the derived constants
(subtree masses, ``dof_invweight0``/``body_invweight0`` used by the constraint solver, ``dof_M0``).
A test checks that every numeric array of the model then equals a freshly compiled one, bit for
bit. The write and ``mj_setConst`` take well under a millisecond; with the new chair summary
(``summarize``) a rider change costs ≈ 4 ms against ≈ 8 ms for a new env (measured).
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import mujoco

from wheelchair_core.chair_summary import ChairSummary
from wheelchair_core.errors import ConfigError
from wheelchair_env import names
from wheelchair_env.chair_config import RiderConfig
from wheelchair_env.chair_model import check_standing
from wheelchair_env.summarize import summarize

if TYPE_CHECKING:  # physics.py calls this module
    from wheelchair_env.physics import ChairPhysics


def set_rider(physics: ChairPhysics, rider: RiderConfig) -> ChairSummary:
    """Give ``physics`` a new rider; returns the chair summary of the changed model.

    Updates ``physics.config`` and ``physics.summary``. Call before placing the chair (the
    state in ``physics.data`` is not re-settled here).

    Raises:
        ConfigError: the chair with this rider cannot stand at rest (CoM outside the base);
            the model is then left as it was.
    """
    config = replace(physics.config, rider=rider)
    m = physics.model
    b = m.body(names.RIDER_BODY).id
    old = (m.body_pos[b].copy(), float(m.body_mass[b]), m.body_inertia[b].copy())
    dx = -config.axle_forward_m  # as in build_chair_spec: frame contents move with the axle
    m.body_pos[b] = (rider.com_forward_m + dx, 0.0, rider.com_height_m)
    m.body_mass[b] = rider.mass_kg
    m.body_inertia[b] = (rider.roll_inertia_kgm2, rider.pitch_inertia_kgm2,
                         rider.yaw_inertia_kgm2)
    # mj_setConst works at qpos0 and writes it into the data it is given: a scratch one, so
    # the chair's state is left alone (a refused rider changes nothing at all)
    scratch = mujoco.MjData(m)
    mujoco.mj_setConst(m, scratch)
    try:
        check_standing(m, config)
    except ConfigError:
        m.body_pos[b], m.body_mass[b], m.body_inertia[b] = old
        mujoco.mj_setConst(m, scratch)
        raise
    physics.config = config
    physics.summary = summarize(m)
    return physics.summary
