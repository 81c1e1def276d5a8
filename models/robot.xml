<!-- One planar robot: a disc on two slide joints, driven by two velocity servos.
     The scene builder (mtg_mujoco/scene.py) attaches N copies of this file and sets the
     scenario's values (mass, radius, kv, ctrlrange, forcerange, contact, joint range) on them;
     the numbers here are SPEC section 6's defaults. See models/README.md. -->
<mujoco model="planar_robot">
  <default>
    <default class="robot">
      <!-- No damping or friction loss: either would bias the servo's steady state. -->
      <joint type="slide" damping="0" frictionloss="0" armature="0" limited="true" range="-0.5 20.5"/>
      <geom type="cylinder" size="0.25 0.1" mass="1" contype="1" conaffinity="1" condim="3"
            rgba="0.9 0.3 0.2 1"/>
      <!-- force = kv (ctrl - qvel); kv = mass / tau with tau = 0.05 s. -->
      <velocity kv="20" ctrllimited="true" ctrlrange="-1 1" forcelimited="false"/>
    </default>
  </default>

  <worldbody>
    <!-- The body sits at the world origin, so each joint's qpos is the world coordinate. -->
    <body name="robot" pos="0 0 0.1" childclass="robot">
      <joint name="x" axis="1 0 0"/>
      <joint name="y" axis="0 1 0"/>
      <geom name="hull"/>
      <site name="heading" type="box" size="0.2 0.03 0.101" rgba="1 1 1 1"/>
    </body>
  </worldbody>

  <actuator>
    <velocity name="vx" joint="x" class="robot"/>
    <velocity name="vy" joint="y" class="robot"/>
  </actuator>
</mujoco>
