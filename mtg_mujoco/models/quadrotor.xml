<!-- A quadrotor: a free body under gravity, driven by a body thrust and three body moments
     at its centre of mass (as MuJoCo Menagerie's Crazyflie 2); the cascade of
     mtg_mujoco/core/bodies.py flies it at a fixed altitude. Mass and inertia are a
     Crazyflie 2's; it is drawn at the size of its safety disc (dynamics.radius), a real one
     being 92 mm across. mtg_mujoco/bodies/quadrotor.py sets the scenario's values. models/README.md. -->
<mujoco model="quadrotor">
  <default>
    <default class="quadrotor">
      <geom contype="0" conaffinity="0" mass="0" group="1"/>
      <motor ctrllimited="true"/>
    </default>
  </default>

  <worldbody>
    <body name="robot" childclass="quadrotor">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="0.027" diaginertia="2.3951e-5 2.3951e-5 3.2347e-5"/>
      <!-- The safety disc for robot and wall contact, not drawn. -->
      <geom name="hull" type="sphere" size="0.25" contype="1" conaffinity="1" condim="3"
            group="3"/>
      <!-- The frame and the rotors meet the floor (contype 4: the ground's conaffinity under
           gravity), and nothing else: a quadrotor that comes down crashes on it. -->
      <geom name="frame" type="cylinder" size="0.05 0.015" contype="4" condim="3"/>
      <geom name="arm1" type="box" size="0.2 0.012 0.006" euler="0 0 45" rgba="0.2 0.2 0.2 1"/>
      <geom name="arm2" type="box" size="0.2 0.012 0.006" euler="0 0 -45" rgba="0.2 0.2 0.2 1"/>
      <geom name="rotor1" type="cylinder" size="0.08 0.004" pos="0.141 0.141 0.012" contype="4"
            condim="3"/>
      <geom name="rotor2" type="cylinder" size="0.08 0.004" pos="-0.141 0.141 0.012" contype="4"
            condim="3"/>
      <geom name="rotor3" type="cylinder" size="0.08 0.004" pos="-0.141 -0.141 0.012" contype="4"
            condim="3"/>
      <geom name="rotor4" type="cylinder" size="0.08 0.004" pos="0.141 -0.141 0.012" contype="4"
            condim="3"/>
      <geom name="nose" type="box" size="0.04 0.015 0.008" pos="0.08 0 0.02" rgba="1 1 1 1"/>
      <site name="thrust" pos="0 0 0"/>
    </body>
  </worldbody>

  <actuator>
    <!-- thrust up to 2.25 m g; moments up to what the rotors 46 mm from the centre give -->
    <motor name="thrust" site="thrust" gear="0 0 1 0 0 0" ctrlrange="0 0.596" class="quadrotor"/>
    <motor name="mx" site="thrust" gear="0 0 0 1 0 0" ctrlrange="-0.01 0.01" class="quadrotor"/>
    <motor name="my" site="thrust" gear="0 0 0 0 1 0" ctrlrange="-0.01 0.01" class="quadrotor"/>
    <motor name="mz" site="thrust" gear="0 0 0 0 0 1" ctrlrange="-0.002 0.002"
           class="quadrotor"/>
  </actuator>
</mujoco>
