<!--
  rotsins-mj: three-axis swing table carrying a single-axis rotation-modulated RLG INS.

  Frames (see README "Frames and units"): the MuJoCo world is the local-level East-North-Up frame,
  fixed to the Earth at the scenario's latitude, longitude and height. Body frames are x right,
  y forward, z up. All values SI (m, kg, kg m^2, N/m, N m/rad, N s/m, N m s/rad).

  Kinematic chain (outer to inner), each hinge driven by a servo = position actuator (kp) plus
  velocity actuator (kv) fed with the profile's angle and rate, with bearing damping and the
  motor's reflected inertia as armature:
    world -> base (pedestal, fixed)
          -> azimuth_frame  hinge "azimuth" about z    (outer)
          -> pitch_frame    hinge "pitch"   about x    (middle)
          -> roll_frame     hinge "roll"    about y    (inner)
          -> case           rigid on the roll frame: the VEHICLE, b-frame
          -> platform       the SHOCK ABSORBER: 3 slide + 3 hinge joints, spring-damper,
                            anchored at the elastic centre (the platform origin)
          -> stator         rigid on the platform
          -> rotor          hinge "turntable" about the platform's z axis, servo-driven
          -> imu            rigid on the rotor; site "imu" is the s-frame, offset from the
                            rotation axis by the lever arm (0.05, 0.02, 0.03) m
  The encoder is the sensor "encoder": the rotor's joint angle (rotor relative to stator).

  IMU block layout (the drawing; the same block in dual_axis.xml). The site "imu" is the gyro
  triad's reference point and axes (the s-frame, the point every scheme navigates). The three
  accelerometers sit each on the block face its input axis points through, as in a navigation-
  grade block (the RLGs' ring around the centre, the accelerometers at its corner): sites
  "accel_x", "accel_y", "accel_z", oriented as "imu". Their lever arms from "imu", in s (m):
    accel_x   ( 0.030, -0.012, -0.018)    3.7 cm
    accel_y   (-0.014,  0.032, -0.018)    3.9 cm
    accel_z   (-0.014, -0.012,  0.026)    3.2 cm
  At 30 deg/s about z the x and y accelerometers see 0.84 and 0.88 mg of centripetal acceleration
  along their input axes (the size effect, w^2 times the arm) that rotation
  does not cancel; the schemes remove it from these lever arms (sensors/compensation.py). Moving
  an accelerometer is an edit of its site; a model without the three sites is a point IMU.
  The gimbal axes intersect at the table centre, 1.0 m above the world origin.

  Shock absorber design (suspended payload = platform + stator + rotor + imu = 15.0 kg, its
  centre of mass 8 cm above and 1 cm off the elastic centre, so translation and rotation couple):
    joint      stiffness        damping
    mount_x    2.4e5 N/m        380 N s/m
    mount_y    3.6e5 N/m        460 N s/m
    mount_z    6.0e5 N/m        600 N s/m
    mount_rx   1.0e4 N m/rad    8   N m s/rad
    mount_ry   1.7e4 N m/rad    10  N m s/rad
    mount_rz   1.0e4 N m/rad    6   N m s/rad
  Coupled modes of the mount with the swing table held by its servos (linearization of this file
  by scripts/mount_modes.py; mjd_transitionFD at the settled state, dt = 1 ms), stored in the custom
  numerics "mount_mode_hz" and "mount_mode_zeta" below and checked against free decay by
  tests/test_mount.py (within 5 %; measured agreement 0.01 % in frequency, 0.04 % in damping):
    mode  freq (Hz)  damping ratio  character
     1     19.09      0.090         x sway with rocking about y (in phase)
     2     21.43      0.080         y sway with rocking about x (in phase)
     3     31.53      0.099         vertical bounce
     4     49.12      0.144         rocking about x with y sway (out of phase)
     5     52.74      0.186         twist about z
     6     59.78      0.132         rocking about y with x sway (out of phase)
  Rerun scripts/mount_modes.py --write after changing any mass, stiffness, damping or gain.
-->
<mujoco model="rotsins_swing_table">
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
                <joint name="mount_rz" type="hinge" axis="0 0 1" stiffness="1.0e4" damping="6"/>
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

                  <!-- turntable rotor, about the platform's z axis -->
                  <body name="rotor" pos="0 0 0.04">
                    <joint name="turntable" type="hinge" axis="0 0 1" damping="0.05" armature="0.01"/>
                    <inertial pos="0 0 0" mass="2.0" diaginertia="0.006 0.006 0.010"/>
                    <geom name="rotor_disc" type="cylinder" size="0.12 0.01" rgba="0.95 0.55 0.10 1"/>
                    <geom name="rotor_mark" type="box" pos="0.10 0 0.012" size="0.015 0.004 0.003" rgba="1 1 1 1"/>

                    <!-- IMU block, rigid on the rotor; the sensor site is the s-frame -->
                    <body name="imu" pos="0 0 0.07">
                      <inertial pos="0.01 0.005 0" mass="6.0" diaginertia="0.030 0.030 0.032"/>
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
  </worldbody>

  <actuator>
    <!-- servo = position loop (kp) + rate loop (kv); natural frequencies about 8, 9, 10 and 15 Hz -->
    <position name="azimuth_pos" joint="azimuth" kp="1.2e5"/>
    <velocity name="azimuth_vel" joint="azimuth" kv="3.0e3"/>
    <position name="pitch_pos" joint="pitch" kp="5.0e4"/>
    <velocity name="pitch_vel" joint="pitch" kv="1.2e3"/>
    <position name="roll_pos" joint="roll" kp="2.0e4"/>
    <velocity name="roll_vel" joint="roll" kv="4.0e2"/>
    <position name="turntable_pos" joint="turntable" kp="6.0e2"/>
    <velocity name="turntable_vel" joint="turntable" kv="9.0"/>
  </actuator>

  <sensor>
    <jointpos name="encoder" joint="turntable"/>
  </sensor>

  <custom>
    <numeric name="mount_mode_hz" data="19.0908 21.4326 31.5251 49.1171 52.7409 59.7758"/>
    <numeric name="mount_mode_zeta" data="0.0904 0.0802 0.0987 0.1442 0.1863 0.1316"/>
  </custom>
</mujoco>
