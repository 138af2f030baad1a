"""Configuration of the chair + rider variant: frozen, validated dataclasses (SI units).

Defaults describe an adult on a power-assisted manual wheelchair (sources in
``models/wheelchair/README.md``). The values here must agree with the MJCF defaults: the
variant is applied to the model by :mod:`wheelchair_env.chair_model` with ``mujoco.MjSpec``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace

from wheelchair_core.errors import ConfigError, check_range


@dataclass(frozen=True)
class RiderConfig:
    """The seated rider, as one rigid body fixed to the seat.

    Attributes:
        mass_kg: rider mass, kg. Default 75 kg: adult male median body mass (ISO 7176-11 test
            dummies are 25, 50, 75, 100 kg; 75 kg is the "adult" dummy).
        com_forward_m: rider CoM ahead of the rear axle, frame level, m. Default 0.15 m: seated
            CoM over the front third of the seat pan (a 0.42 m seat starting 0.0 m behind the axle),
            giving a static rear stability of the occupied chair of about 11°
            (``models/wheelchair/README.md``).
        com_height_m: rider CoM above the rear axle, frame level, m. Default 0.45 m: seat 0.50 m
            above ground, axle 0.305 m, seated CoM about 0.25 m above the seat (Winter, Biomechanics
            and Motor Control of Human Movement, segment tables).
        pitch_inertia_kgm2: rider inertia about the lateral axis through its CoM, kg·m². Default
            4.2 kg·m²: seated adult, from segment inertias (Winter) summed about the joint CoM.
        roll_inertia_kgm2: about the forward axis through the CoM, kg·m². Default 4.0.
        yaw_inertia_kgm2: about the vertical axis through the CoM, kg·m². Default 2.0.
    """

    mass_kg: float = 75.0
    com_forward_m: float = 0.15
    com_height_m: float = 0.45
    pitch_inertia_kgm2: float = 4.2
    roll_inertia_kgm2: float = 4.0
    yaw_inertia_kgm2: float = 2.0

    def __post_init__(self) -> None:
        check_range("rider.mass_kg", self.mass_kg, 20.0, 200.0, "kg")
        check_range("rider.com_forward_m", self.com_forward_m, -0.10, 0.40, "m")
        check_range("rider.com_height_m", self.com_height_m, 0.15, 0.80, "m")
        check_range("rider.pitch_inertia_kgm2", self.pitch_inertia_kgm2, 0.1, 30.0, "kg·m²")
        check_range("rider.roll_inertia_kgm2", self.roll_inertia_kgm2, 0.1, 30.0, "kg·m²")
        check_range("rider.yaw_inertia_kgm2", self.yaw_inertia_kgm2, 0.1, 30.0, "kg·m²")


@dataclass(frozen=True)
class ChairConfig:
    """The chair itself.

    Attributes:
        rider: the seated rider.
        wheel_radius_m: rear drive wheel radius R, m. Default 0.305 m: 24-inch wheel (ISO 5751
            size 24 × 1, 610 mm diameter), the usual rear wheel of manual chairs.
        wheel_mass_kg: one rear wheel with its hub motor, kg. Default 6.0 kg: power-assist hub
            wheels weigh 6-9 kg each (Yamaha JWX-2, Alber e-motion M15/M25 data sheets).
        wheel_spin_inertia_kgm2: one wheel's inertia about its axle, motor included, kg·m².
            Default 0.17: 1.8 kg rim and tyre at 0.29 m (0.15) + 4.2 kg hub at 0.07 m
            radius of gyration (0.02).
        axle_forward_m: how far the rear axle is moved forward from its default place under the
            seat, m (+ forward = less rear stability). Default 0.0. Every part of the frame and the
            rider keeps its place relative to the seat; the casters go with the frame.
        peak_motor_torque_nm: hub-motor torque limit of one wheel, N·m (= the actuator gear, the
            action's full scale). Default 40 N·m: order of the rated peak of power-assist hub drives
            (e-motion M25: about 40 N·m at the wheel; JW II class similar).
        wheel_damping_nms: viscous drag of one wheel hinge, N·m·s/rad. Default 0.45: rolling
            resistance coefficient 0.01 of 100 kg at 1 m/s (``models/wheelchair/README.md``)
            lumped with hub-motor drag as viscous drag.
        anti_tip: add rear anti-tip bars (off by default, as on most delivered chairs).
        anti_tip_clearance_m: anti-tip wheel clearance above level ground, m. Default 0.05 m.
    """

    rider: RiderConfig = field(default_factory=RiderConfig)
    wheel_radius_m: float = 0.305
    wheel_mass_kg: float = 6.0
    wheel_spin_inertia_kgm2: float = 0.17
    axle_forward_m: float = 0.0
    peak_motor_torque_nm: float = 40.0
    wheel_damping_nms: float = 0.45
    anti_tip: bool = False
    anti_tip_clearance_m: float = 0.05

    def __post_init__(self) -> None:
        if not isinstance(self.rider, RiderConfig):
            raise ConfigError("rider", self.rider, "a RiderConfig")
        check_range("chair.wheel_radius_m", self.wheel_radius_m, 0.20, 0.36, "m")
        check_range("chair.wheel_mass_kg", self.wheel_mass_kg, 0.5, 20.0, "kg")
        check_range("chair.wheel_spin_inertia_kgm2", self.wheel_spin_inertia_kgm2, 0.01, 1.0,
                    "kg·m²")
        check_range("chair.axle_forward_m", self.axle_forward_m, -0.10, 0.10, "m")
        check_range("chair.peak_motor_torque_nm", self.peak_motor_torque_nm, 0.0, 150.0, "N·m",
                    low_inclusive=False)
        check_range("chair.wheel_damping_nms", self.wheel_damping_nms, 0.0, 10.0, "N·m·s/rad")
        check_range("chair.anti_tip_clearance_m", self.anti_tip_clearance_m, 0.01, 0.15, "m")
        # The rider's CoM relative to the axle decides whether the chair stands at rest; the
        # combined check is done on the compiled model (chair_model.build_chair_spec).


def rider_config(rider: RiderConfig | Mapping[str, float]) -> RiderConfig:
    """A :class:`RiderConfig` from itself or a mapping of its fields (missing ones default).

    Raises:
        ConfigError: an unknown field (named, with the allowed ones), or not a rider at all.
    """
    if isinstance(rider, Mapping):
        allowed = set(RiderConfig.__dataclass_fields__)
        unknown = sorted(set(rider) - allowed)
        if unknown:
            raise ConfigError(f"rider.{unknown[0]}", rider[unknown[0]],
                              "fields " + ", ".join(sorted(allowed)))
        rider = RiderConfig(**rider)
    if not isinstance(rider, RiderConfig):
        raise ConfigError("rider", rider, "a RiderConfig or a mapping of its fields")
    return rider


def make_chair_config(
    chair: ChairConfig | None = None, rider: RiderConfig | Mapping | None = None
) -> ChairConfig:
    """Combine the env's ``chair`` and ``rider`` kwargs into one :class:`ChairConfig`.

    ``rider`` may be a :class:`RiderConfig` or a dict of its fields; it replaces ``chair.rider``.
    """
    base = chair if chair is not None else ChairConfig()
    if not isinstance(base, ChairConfig):
        raise ConfigError("chair", chair, "a ChairConfig or None")
    if rider is None:
        return base
    return replace(base, rider=rider_config(rider))
