<!-- One planar robot: a disc on two slide joints, driven by two velocity servos.
     mtg_mujoco/scene.py attaches N copies of this file. What the scenario sets (radius, mass,
     servo gain kv = mass / tau, speed and force limits, delay, contact, joint range) is set by
     mtg_mujoco/bodies/point.py and scene.py and only there; this file holds the structure and
     the values no scenario changes.
     See models/README.md. -->
<mujoco model="planar_robot">
  <default>
    <default class="robot">
      <!-- No damping or friction loss: either would bias the servo's steady state. -->
      <joint type="slide" damping="0" frictionloss="0" armature="0" limited="true"/>
      <!-- A sphere: seen from the top camera it is the robot's disc, and sphere-sphere contact
           at one height is exact disc-disc contact, far cheaper than cylinder-cylinder. -->
      <geom type="sphere" condim="3" rgba="0.9 0.3 0.2 1"/>
      <!-- force = kv (ctrl - qvel): a first-order lag with time constant mass / kv. -->
      <velocity ctrllimited="true"/>
    </default>
  </default>

  <worldbody>
    <!-- The body sits above the world origin, so each joint's qpos is the world coordinate. -->
    <body name="robot" childclass="robot">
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
