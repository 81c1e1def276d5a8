<!-- One planar robot: a disc on two slide joints, driven by two velocity servos.
     The scene builder (mtg_mujoco/scene.py) attaches N copies of this file and sets the
     scenario's values (mass, radius, kv, ctrlrange, forcerange, contact, joint range) on them;
     the numbers here are SPEC section 6's defaults. See models/README.md. -->
<mujoco model="planar_robot">
  <default>
    <default class="robot">
      <!-- No damping or friction loss: either would bias the servo's steady state. -->
      <joint type="slide" damping="0" frictionloss="0" armature="0" limited="true" range="-0.5 20.5"/>
      <!-- A sphere: seen from the top camera it is the robot's disc, and sphere-sphere contact
           at one height is exact disc-disc contact, far cheaper than cylinder-cylinder. -->
      <geom type="sphere" size="0.25" mass="1" contype="1" conaffinity="1" condim="3"
            rgba="0.9 0.3 0.2 1"/>
      <!-- force = kv (ctrl - qvel); kv = mass / tau with tau = 0.05 s. -->
      <velocity kv="20" ctrllimited="true" ctrlrange="-1 1" forcelimited="false"/>
    </default>
  </default>

  <worldbody>
    <!-- The body sits above the world origin, so each joint's qpos is the world coordinate. -->
    <body name="robot" pos="0 0 0.25" childclass="robot">
      <joint name="x" axis="1 0 0"/>
      <joint name="y" axis="0 1 0"/>
      <geom name="hull"/>
    </body>
  </worldbody>

  <actuator>
    <velocity name="vx" joint="x" class="robot"/>
    <velocity name="vy" joint="y" class="robot"/>
  </actuator>
</mujoco>
