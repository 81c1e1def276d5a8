<!-- A robot without a geom named hull: refused before a MuJoCo run. -->
<mujoco model="nohull">
  <worldbody>
    <body name="robot" pos="0 0 0.25">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <geom name="shell" type="sphere" size="0.25"/>
    </body>
  </worldbody>
</mujoco>
