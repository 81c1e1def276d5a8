<!-- An omnidirectional base (a holonomic platform, e.g. on mecanum wheels) as a user's body:
     a disc on two slide joints and a yaw hinge, driven by force and torque motors that its own
     controller commands (tests/omni.py). -->
<mujoco model="omni_base">
  <worldbody>
    <body name="robot" pos="0 0 0.25">
      <joint name="x" type="slide" axis="1 0 0" damping="0"/>
      <joint name="y" type="slide" axis="0 1 0" damping="0"/>
      <joint name="yaw" type="hinge" axis="0 0 1" damping="0"/>
      <geom name="hull" type="sphere" size="0.25" mass="4" condim="3" rgba="0 0 0 0"/>
      <geom name="base" type="cylinder" size="0.22 0.05" contype="0" conaffinity="0" mass="0"/>
      <geom name="nose" type="box" size="0.06 0.03 0.01" pos="0.14 0 0.06" contype="0"
            conaffinity="0" mass="0" rgba="1 1 1 1"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="fx" joint="x"/>
    <motor name="fy" joint="y"/>
    <motor name="tz" joint="yaw"/>
  </actuator>
</mujoco>
