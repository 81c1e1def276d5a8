<!-- A differential-drive robot: a chassis on a free joint, two driven wheels on hinges with
     velocity servos, and two free-rolling ball casters; it rests on the ground under gravity
     and moves only by the friction of its tyres (slip is part of the physics).
     mtg_mujoco/scene.py attaches N copies; mtg_mujoco/bodies/unicycle.py sets what the scenario chooses (mass, wheel
     radius, track, speed and torque limits, servo gain, friction, radius); this file holds
     the structure. Defaults: a Pioneer 3-DX (models/README.md). -->
<mujoco model="unicycle">
  <default>
    <default class="unicycle">
      <!-- Drawn, not touched and weightless: the collision and mass geoms are below. -->
      <geom contype="0" conaffinity="0" mass="0" group="1"/>
      <joint damping="0" frictionloss="0" armature="0"/>
      <default class="tyre">
        <!-- A sphere touches the plane at one point, as a thin tyre does (contype 4: the
             ground alone); priority 1: its condim and friction, not the ground's, hold.
             Sliding and torsional friction (condim 4) of rubber on a hard ground. -->
        <geom type="sphere" contype="4" conaffinity="0" condim="4" priority="1" group="3"
              friction="1 0.005 0.0001"/>
      </default>
      <default class="caster">
        <!-- A ball caster rolls freely: a frictionless contact (condim 1, priority 1). -->
        <geom type="sphere" size="0.03" contype="4" conaffinity="0" condim="1" priority="1"
              group="3" mass="0.01"/>
      </default>
      <velocity ctrllimited="true" ctrlrange="-12.3 12.3" forcelimited="true"
                forcerange="-1.5 1.5" kv="0.86"/>
    </default>
  </default>

  <worldbody>
    <!-- The body's origin is the axle's centre on the ground; x points forward. -->
    <body name="robot" childclass="unicycle">
      <freejoint name="root"/>
      <!-- The robot's disc for robot and wall contact (never the ground), and its mass. -->
      <geom name="hull" type="sphere" size="0.25" pos="0 0 0.25" contype="1" conaffinity="1"
            condim="3" group="3" mass="8.1"/>
      <geom name="chassis" type="cylinder" size="0.21 0.06" pos="0 0 0.16"/>
      <geom name="nose" type="box" size="0.06 0.03 0.01" pos="0.14 0 0.23" rgba="1 1 1 1"/>
      <geom name="lead" type="sphere" size="0.035" pos="0.1 0 0.24" rgba="1 1 1 1"/>
      <body name="left" pos="0 0.165 0.0975">
        <joint name="left" type="hinge" axis="0 1 0"/>
        <geom name="left" class="tyre" size="0.0975" mass="0.45"/>
        <geom type="cylinder" size="0.0975 0.025" euler="90 0 0" rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="right" pos="0 -0.165 0.0975">
        <joint name="right" type="hinge" axis="0 1 0"/>
        <geom name="right" class="tyre" size="0.0975" mass="0.45"/>
        <geom type="cylinder" size="0.0975 0.025" euler="90 0 0" rgba="0.1 0.1 0.1 1"/>
      </body>
      <geom name="front" class="caster" pos="0.17 0 0.03"/>
      <geom name="rear" class="caster" pos="-0.17 0 0.03"/>
    </body>
  </worldbody>

  <actuator>
    <velocity name="left" joint="left" class="unicycle"/>
    <velocity name="right" joint="right" class="unicycle"/>
  </actuator>
</mujoco>
