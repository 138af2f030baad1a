"""The one bridge between MJCF names and Python: every name the code uses is here.

``tests/test_model.py`` checks that each of them exists in the compiled model.
"""

from __future__ import annotations

SIDES: tuple[str, str] = ("left", "right")

ROOT_JOINT = "root"
FRAME_BODY = "frame"
RIDER_BODY = "rider"
IMU_SITE = "imu"
TRACKING_CAMERA = "tracking"

DRIVE_WHEEL_BODIES = ("left_drive_wheel", "right_drive_wheel")
DRIVE_WHEEL_JOINTS = ("left_drive_wheel_joint", "right_drive_wheel_joint")
DRIVE_WHEEL_GEOMS = ("left_drive_wheel_collision", "right_drive_wheel_collision")
DRIVE_WHEEL_VISUAL_GEOMS = ("left_drive_wheel_visual", "right_drive_wheel_visual")
CASTER_FORK_BODIES = ("left_caster_fork", "right_caster_fork")
CASTER_WHEEL_BODIES = ("left_caster_wheel", "right_caster_wheel")
CASTER_SWIVEL_JOINTS = ("left_caster_swivel", "right_caster_swivel")
CASTER_WHEEL_JOINTS = ("left_caster_wheel_joint", "right_caster_wheel_joint")
CASTER_WHEEL_GEOMS = ("left_caster_wheel_collision", "right_caster_wheel_collision")
CASTER_WHEEL_VISUAL_GEOMS = ("left_caster_wheel_visual", "right_caster_wheel_visual")
ANTI_TIP_GEOMS = ("left_anti_tip_collision", "right_anti_tip_collision")
BODY_COLLISION_GEOMS = (
    "push_handle_collision",
    "backrest_collision",
    "footrest_collision",
    "rider_head_collision",
)
"""Geoms that touch the ground only when the chair has fallen."""
FOOTREST_GEOMS = ("footrest_collision", "footrest_visual")
"""The footrest, hung from the frame at a fixed ground clearance whatever the wheel size."""

HUB_MOTORS = ("left_hub_motor", "right_hub_motor")
PUSHRIMS = ("left_pushrim", "right_pushrim")
PARKING_BRAKES = ("left_parking_brake", "right_parking_brake")

GYRO_SENSOR = "imu_gyro"
ACCELEROMETER_SENSOR = "imu_accelerometer"
ENCODER_SENSORS = ("left_wheel_encoder", "right_wheel_encoder")
WHEEL_SPEED_SENSORS = ("left_wheel_speed", "right_wheel_speed")
FRAME_ORIENTATION_SENSOR = "frame_orientation"
FRAME_AXIS_SENSORS = ("frame_x_axis", "frame_y_axis", "frame_z_axis")
"""The frame's x (forward), y (left) and z (up) axes in world coordinates, adjacent in
``sensordata`` in this order: the columns of its rotation matrix."""
FRAME_POSITION_SENSOR = "frame_position"
"""World position of the frame's origin, the rear-axle centre, m."""
FRAME_VELOCITY_SENSOR = "frame_linear_velocity"
"""World linear velocity of the rear-axle centre, m/s."""
CASTER_CONTACT_SENSORS = ("left_caster_contact", "right_caster_contact")
FALL_CONTACT_SENSORS = (
    "push_handle_contact",
    "backrest_contact",
    "footrest_contact",
    "rider_head_contact",
)
"""Contact sensors of the parts that touch the ground only in a fall (BODY_COLLISION_GEOMS)."""

HOME_KEY = "home"
