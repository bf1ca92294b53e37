<!-- The quadrotor over a ground plane: physics options, lights, cameras, offscreen buffer. -->
<mujoco model="quad_vtol scene">
  <include file="quadrotor.xml"/>

  <!-- Table I: g = 9.81 m/s^2.  Step and integrator are overridden by the scenario's [sim]. -->
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>

  <statistic center="0 0 0.6" extent="2.0"/>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="-120" elevation="-20"/>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <texture type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.95 0.97 1" width="512" height="3072"/>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.82 0.84 0.86"
             rgb2="0.72 0.74 0.76" markrgb="0.4 0.4 0.4" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="2 2" reflectance="0.1"/>
  </asset>

  <worldbody>
    <light pos="0 0 6" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" friction="0.8 0.02 0.001"/>
    <camera name="side" pos="0 -4.5 0.9" xyaxes="1 0 0 0 0.15 1"/>
  </worldbody>
</mujoco>
