<!--
  rotsins-mj: three-axis swing table carrying a dual-axis rotation-modulated RLG INS.

  The single-axis model (swing_table.xml; read its header for the frames, the units, the swing
  table and the shock absorber, which are the same here to the last number but for the
  isolator's twist damper, below) with its turntable replaced by two axes: the IMU turns about
  the vehicle's yaw axis and about an axis perpendicular to it, so that every gyro and
  accelerometer axis can be modulated.

  Kinematic chain from the case (outer to inner):
    case -> platform       the SHOCK ABSORBER, as in swing_table.xml but for its twist damper
         -> stator         rigid on the platform
         -> rotor          hinge "turntable" about the platform's z axis (the OUTER axis, the
                           vehicle's yaw axis), servo-driven, read by the sensor "encoder"
         -> inner_rotor    hinge "turntable_inner" about the outer rotor's x axis (the INNER
                           axis), 7 cm above the outer rotor, through the outer axis; servo-driven,
                           read by the sensor "encoder_inner"
         -> imu            rigid on the inner rotor, its centre where the two axes meet; site
                           "imu" is the s-frame, 0.05, 0.02, 0.03 m from that point; the
                           accelerometers' sites "accel_x", "accel_y", "accel_z" as in
                           swing_table.xml (its header: the IMU block layout)
  At zero angles every frame of the chain has the case's axes, so C_bs = Rz(a_outer) Rx(a_inner)
  (the mount's deflection and an axis wobble aside). The package reads the axes from this chain:
  the hinges between the case and the IMU that are not the mount's, outer to inner, each named by
  its axis in its own body (z, then x), each with the servo "<joint>_pos" + "<joint>_vel" and a
  jointpos sensor (sim/model.py).

  The suspended payload is the single-axis model's 15.0 kg (platform 4, stator 3, outer yoke 1.5,
  inner cradle 0.5, IMU 6); the IMU's centre of mass is 1 cm off the outer axis along the inner
  one, so the inner axis is balanced (gravity puts no torque on its servo) and the outer rotor's
  imbalance turns with it, as the single-axis rotor's does.

  Turntable servos: the single-axis turntable's bandwidth and damping (kp 600 N m/rad, kv 9 N m
  s/rad on its 0.05275 kg m^2: natural frequency w_n = sqrt(kp / I) = 106.7 rad/s, 17.0 Hz, damping
  ratio (kv + bearing damping) / (2 sqrt(kp I)) = 0.80) on each axis's own inertia I, the diagonal
  of MuJoCo's mass matrix at the axis's joint with all angles zero (armature included): outer
  0.0556 kg m^2, inner 0.0440 kg m^2, so kp = I w_n^2 (632, 500) and kv = 2 zeta w_n I - 0.05
  (9.49, 7.50), rounded: 630 / 9.5 (16.9 Hz, 0.81) and 500 / 7.5 (17.0 Hz, 0.80). The outer
  axis's inertia changes by 5 % as the inner one turns (the IMU block's is not round).

  Coupled modes of the mount with the swing table held by its servos (scripts/mount_modes.py
  --model on this file), stored in the custom numerics below and checked against free decay and
  the isolator band (10-100 Hz, damping 0.05-0.2 of critical) by tests/test_mount.py:
    mode  freq (Hz)  damping ratio  mount participation  character
     1     18.98      0.089          1.00                x sway with rocking about y
     2     21.07      0.084          0.81                rocking about x with y sway, inner servo
     3     31.53      0.099          1.00                vertical bounce
     4     51.07      0.177          0.79                twist about z with rocking about x, both servos
     5     52.87      0.186          0.78                the same, the other phase
     6     59.03      0.132          1.00                rocking about y with x sway
  The servos damp the modes they move: the outer one the twist, as in the single-axis model, and
  the inner one (about x) the rocking about x. Modes 4 and 5 mix the two (about 2 Hz apart here,
  3.6 Hz in the single-axis model), so each takes a share of both servos' damping; with the
  single-axis twist damper (6 N m s/rad) mode 5 was damped 0.203, outside the band. The twist
  damper mount_rz is the one retuned: it is the isolator's (the servos' 0.8 is the turntables'
  tracking design, shared with the single-axis model), it moves only modes 4 and 5 (the others to
  4 digits), and it acts most on mode 5 (at 6: -0.0062 in zeta_5 for a 10 % cut, against -0.0035
  for mount_rx and -0.0029 for mount_y, both of which also take mode 2 towards the band's floor).
  Sized so that mode 5 is damped as the single-axis model's twist mode, 0.186:
  zeta_5(c_rz) = 0.1848, 0.1860, 0.1872 at 4.3, 4.4, 4.5 N m s/rad, so c_rz = 4.4.
  Rerun scripts/mount_modes.py --model models/dual_axis.xml --write after changing any mass,
  stiffness, damping or gain.
-->
<mujoco model="rotsins_swing_table_dual_axis">
  <compiler angle="radian" autolimits="true"/>
  <!-- gravity is overwritten at load time with WGS-84 normal gravity at the scenario's site -->
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.80"/>

  <default>
    <geom contype="0" conaffinity="0"/>
    <joint limited="false"/>
    <default class="gimbal_frame">
      <geom type="box" rgba="0.55 0.57 0.60 1"/>
    </default>
  </default>

  <worldbody>
    <light pos="1.5 -1.5 3" dir="-0.5 0.5 -1" directional="true"/>
    <geom name="floor" type="plane" size="2 2 0.05" rgba="0.25 0.27 0.30 1"/>

    <body name="base">
      <geom name="pedestal" type="cylinder" pos="0 0 0.2" size="0.35 0.2" rgba="0.30 0.32 0.36 1"/>
      <geom name="column" type="cylinder" pos="0 0 0.5" size="0.15 0.1" rgba="0.35 0.37 0.40 1"/>

      <!-- outer frame: azimuth, about world z -->
      <body name="azimuth_frame" pos="0 0 1.0">
        <joint name="azimuth" type="hinge" axis="0 0 1" damping="40" armature="3.0"/>
        <inertial pos="0 0 -0.1" mass="150" diaginertia="30 30 25"/>
        <geom class="gimbal_frame" name="az_plate" pos="0 0 -0.36" size="0.48 0.12 0.04"/>
        <geom class="gimbal_frame" name="az_arm_r" pos="0.46 0 -0.12" size="0.03 0.1 0.24"/>
        <geom class="gimbal_frame" name="az_arm_l" pos="-0.46 0 -0.12" size="0.03 0.1 0.24"/>

        <!-- middle frame: pitch, about the azimuth frame's x -->
        <body name="pitch_frame">
          <joint name="pitch" type="hinge" axis="1 0 0" damping="20" armature="1.5"/>
          <inertial pos="0 0 0" mass="80" diaginertia="10 8 12"/>
          <geom class="gimbal_frame" name="p_side_r" pos="0.40 0 0" size="0.03 0.36 0.05" rgba="0.45 0.52 0.62 1"/>
          <geom class="gimbal_frame" name="p_side_l" pos="-0.40 0 0" size="0.03 0.36 0.05" rgba="0.45 0.52 0.62 1"/>
          <geom class="gimbal_frame" name="p_front" pos="0 0.36 0" size="0.40 0.03 0.05" rgba="0.45 0.52 0.62 1"/>
          <geom class="gimbal_frame" name="p_back" pos="0 -0.36 0" size="0.40 0.03 0.05" rgba="0.45 0.52 0.62 1"/>
          <geom class="gimbal_frame" name="p_axle" type="capsule" fromto="-0.44 0 0 0.44 0 0" size="0.02"/>

          <!-- inner frame: roll, about the pitch frame's y -->
          <body name="roll_frame">
            <joint name="roll" type="hinge" axis="0 1 0" damping="10" armature="0.8"/>
            <inertial pos="0 0 0" mass="40" diaginertia="3 2.5 3.5"/>
            <geom class="gimbal_frame" name="r_cradle" pos="0 0 -0.12" size="0.26 0.30 0.02" rgba="0.62 0.55 0.45 1"/>
            <geom class="gimbal_frame" name="r_axle" type="capsule" fromto="0 -0.34 0 0 0.34 0" size="0.018"/>

            <!-- the INS case, rigid on the roll frame: the vehicle (b-frame) -->
            <body name="case">
              <inertial pos="0 0 -0.05" mass="50" diaginertia="1.2 1.0 1.4"/>
              <site name="vehicle" size="0.01" rgba="1 1 0 1"/>
              <geom name="case_floor" type="box" pos="0 0 -0.09" size="0.22 0.26 0.01" rgba="0.20 0.40 0.35 0.9"/>
              <geom name="case_wall_b" type="box" pos="0 -0.26 0.05" size="0.22 0.005 0.14" rgba="0.20 0.40 0.35 0.35"/>
              <geom name="case_wall_r" type="box" pos="0.22 0 0.05" size="0.005 0.26 0.14" rgba="0.20 0.40 0.35 0.35"/>

              <!-- shock absorber: platform on a 6-DOF spring-damper at its elastic centre -->
              <body name="platform" pos="0 0 -0.06">
                <joint name="mount_x" type="slide" axis="1 0 0" stiffness="2.4e5" damping="380"/>
                <joint name="mount_y" type="slide" axis="0 1 0" stiffness="3.6e5" damping="460"/>
                <joint name="mount_z" type="slide" axis="0 0 1" stiffness="6.0e5" damping="600"/>
                <joint name="mount_rx" type="hinge" axis="1 0 0" stiffness="1.0e4" damping="8"/>
                <joint name="mount_ry" type="hinge" axis="0 1 0" stiffness="1.7e4" damping="10"/>
                <joint name="mount_rz" type="hinge" axis="0 0 1" stiffness="1.0e4" damping="4.4"/>
                <inertial pos="0.01 0 0.01" mass="4.0" diaginertia="0.030 0.030 0.055"/>
                <geom name="mount_plate" type="box" pos="0 0 0" size="0.16 0.16 0.012" rgba="0.70 0.70 0.72 1"/>
                <geom name="isolator_1" type="cylinder" pos="0.15 0.15 -0.02" size="0.02 0.012" rgba="0.1 0.1 0.1 1"/>
                <geom name="isolator_2" type="cylinder" pos="-0.15 0.15 -0.02" size="0.02 0.012" rgba="0.1 0.1 0.1 1"/>
                <geom name="isolator_3" type="cylinder" pos="0.15 -0.15 -0.02" size="0.02 0.012" rgba="0.1 0.1 0.1 1"/>
                <geom name="isolator_4" type="cylinder" pos="-0.15 -0.15 -0.02" size="0.02 0.012" rgba="0.1 0.1 0.1 1"/>

                <!-- turntable stator, rigid on the platform -->
                <body name="stator" pos="0 0 0.04">
                  <inertial pos="0.01 0 0" mass="3.0" diaginertia="0.012 0.012 0.020"/>
                  <geom name="stator_housing" type="cylinder" size="0.11 0.028" rgba="0.35 0.35 0.38 1"/>

                  <!-- outer rotor: a yoke about the platform's z axis (the vehicle's yaw axis), servo-driven -->
                  <body name="rotor" pos="0 0 0.04">
                    <joint name="turntable" type="hinge" axis="0 0 1" damping="0.05" armature="0.01"/>
                    <inertial pos="0 0 0.03" mass="1.5" diaginertia="0.012 0.006 0.010"/>
                    <geom name="rotor_disc" type="cylinder" size="0.12 0.01" rgba="0.95 0.55 0.10 1"/>
                    <geom name="rotor_mark" type="box" pos="0 0.10 0.012" size="0.004 0.015 0.003" rgba="1 1 1 1"/>
                    <geom name="yoke_r" type="box" pos="0.125 0 0.055" size="0.008 0.03 0.06" rgba="0.95 0.55 0.10 1"/>
                    <geom name="yoke_l" type="box" pos="-0.125 0 0.055" size="0.008 0.03 0.06" rgba="0.95 0.55 0.10 1"/>

                    <!-- inner rotor: a cradle about the outer rotor's x axis, through the outer axis -->
                    <body name="inner_rotor" pos="0 0 0.07">
                      <joint name="turntable_inner" type="hinge" axis="1 0 0" damping="0.05" armature="0.01"/>
                      <inertial pos="0 0 0" mass="0.5" diaginertia="0.004 0.002 0.003"/>
                      <geom name="inner_axle" type="capsule" fromto="-0.118 0 0 0.118 0 0" size="0.008" rgba="0.85 0.85 0.30 1"/>
                      <geom name="inner_ring" type="box" pos="0 0 -0.066" size="0.1 0.1 0.004" rgba="0.85 0.85 0.30 1"/>
                      <geom name="inner_mark" type="box" pos="0.10 0 0.075" size="0.015 0.004 0.003" rgba="1 1 1 1"/>

                      <!-- IMU block, rigid on the inner rotor, its centre on both axes; the sensor site is the s-frame -->
                      <body name="imu" pos="0 0 0">
                        <inertial pos="0.01 0 0" mass="6.0" diaginertia="0.030 0.030 0.032"/>
                        <geom name="imu_block" type="box" size="0.09 0.09 0.06" rgba="0.15 0.35 0.80 1"/>
                        <site name="imu" pos="0.05 0.02 0.03" size="0.008" rgba="1 0 0 1"/>
                        <!-- the accelerometers, each on the block face its input axis points through (IMU block layout:
                             rotsins_mj/models/swing_table.xml's header), oriented as the site imu -->
                        <site name="accel_x" pos="0.080 0.008 0.012" size="0.005" rgba="1 0.5 0.5 1"/>
                        <site name="accel_y" pos="0.036 0.052 0.012" size="0.005" rgba="0.5 1 0.5 1"/>
                        <site name="accel_z" pos="0.036 0.008 0.056" size="0.005" rgba="0.5 0.5 1 1"/>
                      </body>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- servo = position loop (kp) + rate loop (kv); natural frequencies about 8, 9, 10 and 17 Hz (both turntable axes) -->
    <position name="azimuth_pos" joint="azimuth" kp="1.2e5"/>
    <velocity name="azimuth_vel" joint="azimuth" kv="3.0e3"/>
    <position name="pitch_pos" joint="pitch" kp="5.0e4"/>
    <velocity name="pitch_vel" joint="pitch" kv="1.2e3"/>
    <position name="roll_pos" joint="roll" kp="2.0e4"/>
    <velocity name="roll_vel" joint="roll" kv="4.0e2"/>
    <position name="turntable_pos" joint="turntable" kp="6.3e2"/>
    <velocity name="turntable_vel" joint="turntable" kv="9.5"/>
    <position name="turntable_inner_pos" joint="turntable_inner" kp="5.0e2"/>
    <velocity name="turntable_inner_vel" joint="turntable_inner" kv="7.5"/>
  </actuator>

  <sensor>
    <jointpos name="encoder" joint="turntable"/>
    <jointpos name="encoder_inner" joint="turntable_inner"/>
  </sensor>

  <custom>
    <numeric name="mount_mode_hz" data="18.9771 21.0695 31.5290 51.0677 52.8730 59.0253"/>
    <numeric name="mount_mode_zeta" data="0.0891 0.0836 0.0987 0.1773 0.1860 0.1325"/>
  </custom>
</mujoco>
