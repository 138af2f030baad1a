<!--
  Power-assisted manual wheelchair with rider (rear-wheel drive, two front swivel casters).
  SI units throughout, angles in radians. Parameters and their sources: README.md in this folder.
  The frame body's origin is the centre of the rear axle; x forward, y left, z up.
  Variants (rider, wheel radius, axle position, motor limit, anti-tip bars) are made at load time
  with mujoco.MjSpec by wheelchair_env.chair_model, never by editing this text.
-->
<mujoco model="power_assisted_wheelchair">
  <compiler angle="radian" autolimits="true"/>

  <option timestep="0.001" integrator="implicitfast" cone="elliptic" impratio="100"/>

  <default>
    <default class="wheelchair">
      <!-- Chair geoms collide with the terrain (contype 1) but never with each other. -->
      <geom contype="2" conaffinity="1" condim="3" friction="1.0 0.005 0.0001"/>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0" rgba="0.25 0.27 0.30 1"/>
        <default class="rider_visual">
          <geom rgba="0.20 0.35 0.60 1"/>
        </default>
        <default class="tyre_visual">
          <geom rgba="0.08 0.08 0.08 1"/>
        </default>
      </default>
      <default class="collision">
        <geom group="3" density="0" rgba="0.8 0.2 0.2 0.4"/>
        <!-- Parts that must never touch the ground: touching it means the chair has tipped. -->
        <default class="body_collision">
          <geom type="capsule"/>
        </default>
      </default>
      <default class="drive_wheel">
        <!-- damping: B_M/2, hub drag + rolling resistance lumped as viscous (README). -->
        <joint type="hinge" axis="0 1 0" damping="0.45"/>
        <geom type="cylinder" size="0.305 0.016" zaxis="0 1 0" group="3" density="0"
              friction="1.0 0.005 0.0001"/>
      </default>
      <default class="caster_swivel">
        <joint type="hinge" axis="0 0 1" damping="0.02"/>
      </default>
      <default class="caster_wheel">
        <joint type="hinge" axis="0 1 0" damping="0.002"/>
        <!-- A sphere: one contact point. A cylinder touches with two points 28 mm apart whose
             friction resists the swivel (scrub) far more than a rolling caster tyre does, and
             hides the downhill turn on cross slopes. -->
        <geom type="sphere" size="0.075" group="3" density="0" friction="1.0 0.005 0.0001"/>
      </default>
      <default class="hub_motor">
        <!-- gear = peak hub-motor torque per wheel (N·m); action in [-1, 1]. -->
        <motor gear="40" ctrlrange="-1 1"/>
      </default>
      <default class="pushrim">
        <!-- The rider's hand-rim torque, N·m, applied between frame and wheel like the motor. -->
        <motor gear="1" ctrlrange="-200 200"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="frame" pos="0 0 0.305" childclass="wheelchair">
      <freejoint name="root"/>
      <!-- Frame, seat, footrests, push handles, battery: 12 kg (README). -->
      <inertial pos="0.10 0 0.22" mass="12" diaginertia="0.50 0.60 0.50"/>
      <site name="imu" pos="0 0 0" size="0.02" group="4"/>
      <camera name="tracking" pos="0.3 -3.0 0.6" xyaxes="1 0 0 0 0.2 1" mode="trackcom"/>
      <camera name="side" pos="0.3 -2.5 0.3" xyaxes="1 0 0 0 0 1" mode="track"/>

      <geom name="seat_visual" class="visual" type="box" pos="0.20 0 0.20" size="0.21 0.22 0.02"/>
      <geom name="backrest_visual" class="visual" type="box" pos="-0.04 0 0.45" size="0.02 0.21 0.24"/>
      <geom name="left_side_tube_visual" class="visual" type="capsule" size="0.014"
            fromto="-0.06 0.23 0.70 0.46 0.23 -0.13"/>
      <geom name="right_side_tube_visual" class="visual" type="capsule" size="0.014"
            fromto="-0.06 -0.23 0.70 0.46 -0.23 -0.13"/>
      <geom name="footrest_visual" class="visual" type="box" pos="0.58 0 -0.17" size="0.06 0.16 0.01"/>
      <geom name="battery_visual" class="visual" type="box" pos="0.12 0 0.10" size="0.10 0.08 0.05"
            rgba="0.1 0.1 0.1 1"/>

      <!-- Tip detection: push handles and footrest touching the ground means a fall. -->
      <geom name="push_handle_collision" class="body_collision" size="0.02"
            fromto="-0.10 -0.22 0.72 -0.10 0.22 0.72"/>
      <geom name="backrest_collision" class="body_collision" size="0.03"
            fromto="-0.06 -0.20 0.25 -0.06 0.20 0.25"/>
      <geom name="footrest_collision" class="body_collision" size="0.02"
            fromto="0.60 -0.15 -0.17 0.60 0.15 -0.17"/>

      <body name="rider" pos="0.15 0 0.45">
        <!-- Rider CoM (75 kg adult, seated): the body origin IS the CoM (README). -->
        <inertial pos="0 0 0" mass="75" diaginertia="4.0 4.2 2.0"/>
        <geom name="rider_torso_visual" class="rider_visual" type="capsule" size="0.15"
              fromto="-0.08 0 -0.15 -0.10 0 0.25"/>
        <geom name="rider_head_visual" class="rider_visual" type="sphere" size="0.10" pos="-0.08 0 0.45"/>
        <geom name="rider_left_thigh_visual" class="rider_visual" type="capsule" size="0.07"
              fromto="-0.05 0.10 -0.17 0.30 0.10 -0.17"/>
        <geom name="rider_right_thigh_visual" class="rider_visual" type="capsule" size="0.07"
              fromto="-0.05 -0.10 -0.17 0.30 -0.10 -0.17"/>
        <geom name="rider_left_shank_visual" class="rider_visual" type="capsule" size="0.05"
              fromto="0.32 0.10 -0.20 0.40 0.10 -0.58"/>
        <geom name="rider_right_shank_visual" class="rider_visual" type="capsule" size="0.05"
              fromto="0.32 -0.10 -0.20 0.40 -0.10 -0.58"/>
        <geom name="rider_head_collision" class="body_collision" type="sphere" size="0.10"
              pos="-0.08 0 0.45"/>
      </body>

      <body name="left_drive_wheel" pos="0 0.28 0">
        <!-- 6 kg hub-motor wheel; 0.17 kg·m² spin inertia incl. motor (README). -->
        <inertial pos="0 0 0" mass="6.0" diaginertia="0.09 0.17 0.09"/>
        <joint name="left_drive_wheel_joint" class="drive_wheel"/>
        <geom name="left_drive_wheel_collision" class="drive_wheel"/>
        <geom name="left_drive_wheel_visual" class="tyre_visual" type="cylinder" size="0.305 0.016"
              zaxis="0 1 0"/>
        <geom name="left_drive_wheel_spoke_visual" class="visual" type="box" size="0.28 0.018 0.012"/>
      </body>
      <body name="right_drive_wheel" pos="0 -0.28 0">
        <inertial pos="0 0 0" mass="6.0" diaginertia="0.09 0.17 0.09"/>
        <joint name="right_drive_wheel_joint" class="drive_wheel"/>
        <geom name="right_drive_wheel_collision" class="drive_wheel"/>
        <geom name="right_drive_wheel_visual" class="tyre_visual" type="cylinder" size="0.305 0.016"
              zaxis="0 1 0"/>
        <geom name="right_drive_wheel_spoke_visual" class="visual" type="box" size="0.28 0.018 0.012"/>
      </body>

      <!-- Casters: vertical swivel at x = 0.46 m, 45 mm trail, 75 mm wheel (README). -->
      <body name="left_caster_fork" pos="0.46 0.20 -0.13">
        <inertial pos="-0.02 0 -0.05" mass="0.30"
                  diaginertia="0.0006 0.0006 0.0003"/>
        <joint name="left_caster_swivel" class="caster_swivel"/>
        <geom name="left_caster_fork_visual" class="visual" type="capsule" size="0.01"
              fromto="0 0 0 -0.045 0 -0.10"/>
        <body name="left_caster_wheel" pos="-0.045 0 -0.10">
          <inertial pos="0 0 0" mass="0.25"
                    diaginertia="0.0004 0.0007 0.0004"/>
          <joint name="left_caster_wheel_joint" class="caster_wheel"/>
          <geom name="left_caster_wheel_collision" class="caster_wheel"/>
          <geom name="left_caster_wheel_visual" class="tyre_visual" type="cylinder" size="0.075 0.014"
                zaxis="0 1 0"/>
        </body>
      </body>
      <body name="right_caster_fork" pos="0.46 -0.20 -0.13">
        <inertial pos="-0.02 0 -0.05" mass="0.30"
                  diaginertia="0.0006 0.0006 0.0003"/>
        <joint name="right_caster_swivel" class="caster_swivel"/>
        <geom name="right_caster_fork_visual" class="visual" type="capsule" size="0.01"
              fromto="0 0 0 -0.045 0 -0.10"/>
        <body name="right_caster_wheel" pos="-0.045 0 -0.10">
          <inertial pos="0 0 0" mass="0.25"
                    diaginertia="0.0004 0.0007 0.0004"/>
          <joint name="right_caster_wheel_joint" class="caster_wheel"/>
          <geom name="right_caster_wheel_collision" class="caster_wheel"/>
          <geom name="right_caster_wheel_visual" class="tyre_visual" type="cylinder" size="0.075 0.014"
                zaxis="0 1 0"/>
        </body>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- Parking brakes: hold each drive wheel at a fixed angle relative to the frame. Inactive by
         default; the env sets polycoef[0] to the current angle and activates them. -->
    <joint name="left_parking_brake" joint1="left_drive_wheel_joint" active="false"
           solref="0.004 1"/>
    <joint name="right_parking_brake" joint1="right_drive_wheel_joint" active="false"
           solref="0.004 1"/>
  </equality>

  <actuator>
    <motor name="left_hub_motor" class="hub_motor" joint="left_drive_wheel_joint"/>
    <motor name="right_hub_motor" class="hub_motor" joint="right_drive_wheel_joint"/>
    <motor name="left_pushrim" class="pushrim" joint="left_drive_wheel_joint"/>
    <motor name="right_pushrim" class="pushrim" joint="right_drive_wheel_joint"/>
  </actuator>

  <sensor>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accelerometer" site="imu"/>
    <jointpos name="left_wheel_encoder" joint="left_drive_wheel_joint"/>
    <jointpos name="right_wheel_encoder" joint="right_drive_wheel_joint"/>
    <jointvel name="left_wheel_speed" joint="left_drive_wheel_joint"/>
    <jointvel name="right_wheel_speed" joint="right_drive_wheel_joint"/>
    <framequat name="frame_orientation" objtype="body" objname="frame"/>
    <!-- The frame's pose and velocity in world axes, for the env's ground truth: its axes (the
         columns of its rotation matrix, in this order), the rear-axle centre and its velocity
         (objtype xbody: the body's own frame, not its inertial frame). -->
    <framexaxis name="frame_x_axis" objtype="xbody" objname="frame"/>
    <frameyaxis name="frame_y_axis" objtype="xbody" objname="frame"/>
    <framezaxis name="frame_z_axis" objtype="xbody" objname="frame"/>
    <framepos name="frame_position" objtype="xbody" objname="frame"/>
    <framelinvel name="frame_linear_velocity" objtype="xbody" objname="frame"/>
    <!-- Contact flags (1 = touching anything): casters on the ground, and parts that only touch
         the ground in a fall. -->
    <contact name="left_caster_contact" geom1="left_caster_wheel_collision" data="found" num="1"/>
    <contact name="right_caster_contact" geom1="right_caster_wheel_collision" data="found" num="1"/>
    <contact name="push_handle_contact" geom1="push_handle_collision" data="found" num="1"/>
    <contact name="backrest_contact" geom1="backrest_collision" data="found" num="1"/>
    <contact name="footrest_contact" geom1="footrest_collision" data="found" num="1"/>
    <contact name="rider_head_contact" geom1="rider_head_collision" data="found" num="1"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 0.305 1 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
