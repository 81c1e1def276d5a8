<!-- The coverage arena: the domain A = [0, Lx] x [0, Ly] as a ground plane that carries the heat-map
     texture, a light and a top-down camera. Robots are attached by mtg_mujoco/scene.py, which also
     sizes the ground and the camera to the scenario's domain. See models/README.md. -->
<mujoco model="coverage_scene">
  <!-- method §1 and §6: h = 2 ms, implicitfast (exact, unconditionally stable velocity servos).
       Gravity is off: the robots are planar and the ground carries them without contact. -->
  <option timestep="0.002" integrator="implicitfast" gravity="0 0 0"/>

  <visual>
    <global offwidth="640" offheight="480"/>
    <headlight ambient="0.55 0.55 0.55" diffuse="0.35 0.35 0.35" specular="0 0 0"/>
    <quality shadowsize="0" offsamples="0"/>
  </visual>

  <asset>
    <!-- Overwritten at run time with the current target or model (mjr_uploadTexture). -->
    <texture name="heatmap" type="2d" builtin="flat" width="128" height="128" rgb1="0.2 0.2 0.3"/>
    <material name="heatmap" texture="heatmap" texrepeat="1 1" texuniform="false"
              specular="0" shininess="0" reflectance="0" emission="0.6"/>
  </asset>

  <worldbody>
    <light name="sun" pos="10 10 40" dir="0 0 -1" directional="true" castshadow="false"
           diffuse="0.4 0.4 0.4"/>
    <!-- No ground contact: contype = conaffinity = 0 (bodies under gravity get conaffinity 4). -->
    <geom name="ground" type="plane" pos="10 10 0" size="10 10 0.1" material="heatmap"
          contype="0" conaffinity="0"/>
    <camera name="top" pos="10 10 30" xyaxes="1 0 0 0 1 0" fovy="40"/>
  </worldbody>
</mujoco>
