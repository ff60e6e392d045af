<!-- glx's modified Reacher-v2 (paper IV.A.2): gym's Reacher-v2 arm without target or
     arena; links 0.1 m (capsules, radius 0.01), the fingertip a body 0.11 m from the
     second joint holding gym's sphere geom (radius 0.01, mass from the default density)
     and the site whose velocity is (vx, vy); armature 1, damping 1, gear 200,
     ctrlrange +-0.2, RK4, timestep 0.01 s. -->
<mujoco model="reacher2">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option gravity="0 0 -9.81" integrator="RK4" timestep="0.01"/>
  <default>
    <joint armature="1" damping="1" type="hinge" axis="0 0 1"/>
    <geom contype="0" conaffinity="0" type="capsule" size="0.01" rgba="0.0 0.4 0.6 1"/>
    <motor ctrllimited="true" ctrlrange="-0.2 0.2" gear="200"/>
  </default>
  <worldbody>
    <body name="link0" pos="0 0 0.01">
      <joint name="joint0" limited="false"/>
      <geom name="link0" fromto="0 0 0 0.1 0 0"/>
      <body name="link1" pos="0.1 0 0">
        <joint name="joint1" limited="true" range="-3.0 3.0"/>
        <geom name="link1" fromto="0 0 0 0.1 0 0"/>
        <body name="fingertip" pos="0.11 0 0">
          <geom name="fingertip" type="sphere" size="0.01" rgba="0.0 0.8 0.6 1"/>
          <site name="fingertip" pos="0 0 0" size="0.01"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor0" joint="joint0"/>
    <motor name="motor1" joint="joint1"/>
  </actuator>
</mujoco>
