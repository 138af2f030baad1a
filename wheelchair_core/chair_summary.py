"""The chair summary: the physical parameters a controller may know (SPEC §3, §4).

Pure Python and numpy (no MuJoCo import) so that ``controllers/`` can depend on it. The env derives
one from the *compiled* MuJoCo model (see :mod:`wheelchair_env.summarize`) and exposes it as
``env.unwrapped.chair``; controllers must take every physical number from here.

Symbols follow SPEC §2-§4. "Body" means everything that pitches about the rear axle: frame, seat,
battery, rider, casters and forks; "wheels" means the two rear drive wheels with their hub motors.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class ChairSummary:
    """Physical parameters of one chair + rider, SI units.

    Attributes:
        wheel_radius_m: R, rear drive wheel radius, m.
        track_width_m: lateral distance between the two rear wheel contact points, m.
        wheel_mass_kg: M, mass of both rear wheels with hub motors together, kg.
        wheel_inertia_kgm2: J_M, spin inertia of both rear wheels (motor rotor included) about
            the axle, together, kg·m².
        wheel_damping_nms: B_M, viscous drag of both wheel hinges (bearing + motor) together,
            N·m·s/rad (torque = −B_M·ωf).
        body_mass_kg: m, mass of the body (frame, rider, casters), kg.
        body_pitch_inertia_kgm2: J_m, pitch inertia of the body about its own centre of mass, kg·m².
        pitch_damping_nms: B_m, viscous pitch damping of the body about the axle, N·m·s/rad.
        com_forward_m: body CoM ahead of the rear axle with the frame level (θp = 0), m.
        com_height_m: body CoM above the rear axle with the frame level, m.
        caster_base_m: horizontal distance from rear axle to caster contact points, level, m.
        peak_motor_torque_nm: hub-motor torque limit of one wheel, N·m (= actuator gear).
        gravity_m_s2: g, m/s².
        total_mass_kg: everything (body + wheels), kg.
        static_stability_braked_rad: ISO 7176-1 static rear stability: slope angle at which the
            chair with braked wheels tips about the rear-wheel contact line, rad.
    """

    wheel_radius_m: float
    track_width_m: float
    wheel_mass_kg: float
    wheel_inertia_kgm2: float
    wheel_damping_nms: float
    body_mass_kg: float
    body_pitch_inertia_kgm2: float
    pitch_damping_nms: float
    com_forward_m: float
    com_height_m: float
    caster_base_m: float
    peak_motor_torque_nm: float
    gravity_m_s2: float
    total_mass_kg: float
    static_stability_braked_rad: float

    # --- SPEC symbols derived from the above -------------------------------------------------

    @property
    def com_distance_m(self) -> float:
        """l: distance from the rear axle to the body CoM, m."""
        return math.hypot(self.com_forward_m, self.com_height_m)

    @property
    def theta_tip_rad(self) -> float:
        """θtip: frame pitch (nose-up +) at which the body CoM is straight above the axle, rad."""
        return math.atan2(self.com_forward_m, self.com_height_m)

    @property
    def wheel_axis_inertia_kgm2(self) -> float:
        """Jf = (M + m)·R² + J_M: inertia seen by the total drive torque τf on ωf, kg·m².

        Eq. (3) with the pitch coupling dropped; the observer's wheel model (SPEC §3, eq. 2).
        """
        r = self.wheel_radius_m
        return (self.wheel_mass_kg + self.body_mass_kg) * r * r + self.wheel_inertia_kgm2

    @property
    def wheel_axis_damping_nms(self) -> float:
        """Bf: damping of the wheel axis in the observer model, N·m·s/rad (= B_M)."""
        return self.wheel_damping_nms

    @property
    def pitch_axis_inertia_kgm2(self) -> float:
        """Jp = J_m + m·l²: pitch inertia of the body about the rear axle, kg·m²."""
        return self.body_pitch_inertia_kgm2 + self.body_mass_kg * self.com_distance_m**2

    @property
    def pitch_axis_damping_nms(self) -> float:
        """Bp: pitch damping in the observer model, N·m·s/rad (= B_m)."""
        return self.pitch_damping_nms

    @property
    def k_rad_s(self) -> float:
        """k: the separatrix slope, 1/s (SPEC §4): linearised φ̈ = k²·φ at the balance point.

        k² = m g l / (J_m + m l² − (m l R)² / ((M + m) R² + J_M)).
        """
        m, dist, r = self.body_mass_kg, self.com_distance_m, self.wheel_radius_m
        den = self.pitch_axis_inertia_kgm2 - (m * dist * r) ** 2 / self.wheel_axis_inertia_kgm2
        return math.sqrt(m * self.gravity_m_s2 * dist / den)

    def torque_to_action(self, torque_nm: float) -> float:
        """Convert a hub-motor torque (N·m, + forward) to the env's action fraction in [−1, 1]."""
        return torque_nm / self.peak_motor_torque_nm

    def action_to_torque(self, action: float) -> float:
        """Convert an action fraction to hub-motor torque, N·m."""
        return action * self.peak_motor_torque_nm
