<!--
  quad_vtol quadrotor: the vehicle of the paper's Table I as one free rigid body.

  Frames: body frame FLU (x forward, y left, z up), origin at the centre of mass.
  Rotor layout (PAPER_NOTES 6, eq. 4 of the paper): an X configuration with rotors 1..4 at
  body (x, y) = (l, -l), (-l, -l), (-l, l), (l, l), l = 0.33 m (Table I), so that
  sum_i r_i x (0, 0, f_i) reproduces eq. 4's roll and pitch rows exactly.
  Yaw reaction torque enters through the actuator gear: rotors 1 and 3 produce -c f,
  rotors 2 and 4 +c f (eq. 4, tau_3 = c(-f1 + f2 - f3 + f4)).  c = 0.016 m is not in the
  paper (docs/assumptions.md).

  Rotors here are the paper's ideal actuators (two-sided, unlimited, no lag).  The one-sided,
  limited, lagged rotor is made from this file by quad_vtol.model (scenario key vehicle.rotor).

  Linear drag of Table I is applied per degree of freedom by quad_vtol.model from the two
  custom numerics below (MJCF joint damping is one value for all six dofs of a free joint):
    translational: F = -K v (world frame), K = (Kx, Ky, Kz)         [N s/m], eq. 1
    rotational:    tau = -(l K_phi, l K_theta, K_psi) * omega_body   [N m s], eq. 2
-->
<mujoco model="quad_vtol quadrotor">
  <compiler angle="radian" autolimits="true"/>

  <custom>
    <numeric name="translational_drag" data="0.01 0.01 0.01"/>
    <numeric name="rotational_drag" data="0.012 0.012 0.012"/>
  </custom>

  <default>
    <default class="quadrotor">
      <site group="5"/>
      <general ctrllimited="false" forcelimited="false" gaintype="fixed" biastype="none"/>
      <default class="visual">
        <geom type="capsule" contype="0" conaffinity="0" group="2" density="0" rgba="0.25 0.25 0.28 1"/>
        <default class="rotor">
          <geom type="cylinder" size="0.18 0.004" rgba="0.75 0.82 0.9 0.45"/>
        </default>
      </default>
      <default class="collision">
        <geom group="3" density="0" friction="0.8 0.02 0.001" condim="3"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="quadrotor" pos="0 0 0.138" childclass="quadrotor">
      <freejoint name="root"/>
      <!-- Table I: m = 1.5 kg, I_x = I_y = 0.075, I_z = 0.13 kg m^2 -->
      <inertial pos="0 0 0" mass="1.5" diaginertia="0.075 0.075 0.13"/>
      <camera name="chase" mode="trackcom" pos="-2.4 -1.6 1.0" xyaxes="0.55 -0.83 0 0.26 0.17 0.95"/>
      <site name="imu" pos="0 0 0"/>

      <geom name="hull" class="visual" type="box" size="0.09 0.09 0.03" rgba="0.15 0.35 0.65 1"/>
      <geom name="arm1" class="visual" size="0.012" fromto="0 0 0  0.33 -0.33 0"/>
      <geom name="arm2" class="visual" size="0.012" fromto="0 0 0 -0.33 -0.33 0"/>
      <geom name="arm3" class="visual" size="0.012" fromto="0 0 0 -0.33  0.33 0"/>
      <geom name="arm4" class="visual" size="0.012" fromto="0 0 0  0.33  0.33 0"/>
      <geom name="rotor1" class="rotor" pos=" 0.33 -0.33 0.02" rgba="0.9 0.3 0.3 0.5"/>
      <geom name="rotor2" class="rotor" pos="-0.33 -0.33 0.02"/>
      <geom name="rotor3" class="rotor" pos="-0.33  0.33 0.02"/>
      <geom name="rotor4" class="rotor" pos=" 0.33  0.33 0.02" rgba="0.9 0.3 0.3 0.5"/>

      <!-- landing gear: four legs ending in spherical feet, the only collision geoms besides the hull -->
      <geom name="leg1" class="visual" size="0.008" fromto=" 0.06 -0.06 -0.02  0.16 -0.16 -0.12"/>
      <geom name="leg2" class="visual" size="0.008" fromto="-0.06 -0.06 -0.02 -0.16 -0.16 -0.12"/>
      <geom name="leg3" class="visual" size="0.008" fromto="-0.06  0.06 -0.02 -0.16  0.16 -0.12"/>
      <geom name="leg4" class="visual" size="0.008" fromto=" 0.06  0.06 -0.02  0.16  0.16 -0.12"/>
      <geom name="foot1" class="collision" type="sphere" size="0.018" pos=" 0.16 -0.16 -0.12"/>
      <geom name="foot2" class="collision" type="sphere" size="0.018" pos="-0.16 -0.16 -0.12"/>
      <geom name="foot3" class="collision" type="sphere" size="0.018" pos="-0.16  0.16 -0.12"/>
      <geom name="foot4" class="collision" type="sphere" size="0.018" pos=" 0.16  0.16 -0.12"/>
      <geom name="hull_collision" class="collision" type="box" size="0.09 0.09 0.03"/>

      <!-- thrust sites: z axis along the rotor axis (body z) -->
      <site name="thrust1" pos=" 0.33 -0.33 0"/>
      <site name="thrust2" pos="-0.33 -0.33 0"/>
      <site name="thrust3" pos="-0.33  0.33 0"/>
      <site name="thrust4" pos=" 0.33  0.33 0"/>
    </body>
  </worldbody>

  <actuator>
    <!-- force f_i (N) along the site z axis; gear[5] = -/+ c gives the yaw reaction torque -->
    <general name="thrust1" class="quadrotor" site="thrust1" gear="0 0 1 0 0 -0.016"/>
    <general name="thrust2" class="quadrotor" site="thrust2" gear="0 0 1 0 0  0.016"/>
    <general name="thrust3" class="quadrotor" site="thrust3" gear="0 0 1 0 0 -0.016"/>
    <general name="thrust4" class="quadrotor" site="thrust4" gear="0 0 1 0 0  0.016"/>
  </actuator>

  <sensor>
    <framepos name="position" objtype="site" objname="imu"/>
    <framequat name="orientation" objtype="site" objname="imu"/>
    <gyro name="body_rate" site="imu"/>
  </sensor>

  <keyframe>
    <!-- hover: f_i = m g / 4 = 1.5 * 9.81 / 4 N (Table I) -->
    <key name="hover" qpos="0 0 1.0 1 0 0 0" ctrl="3.67875 3.67875 3.67875 3.67875"/>
  </keyframe>
</mujoco>
