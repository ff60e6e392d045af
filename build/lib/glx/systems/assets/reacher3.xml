<!-- glx's 3-link reacher (paper IV.A.3): the Reacher-v2 link style with a third link;
     links 0.1 m, fingertip 0.11 m from the third joint, all joints unlimited,
     armature 1, damping 1, gear 200, ctrlrange +-0.2, RK4, timestep 0.01 s. -->
<mujoco model="reacher3">
  <compiler angle="radian" inertiafromgeom="true"/>
  <option gravity="0 0 -9.81" integrator="RK4" timestep="0.01"/>
  <default>
    <joint armature="1" damping="1" type="hinge" axis="0 0 1" limited="false"/>
    <geom contype="0" conaffinity="0" type="capsule" size="0.01" rgba="0.0 0.4 0.6 1"/>
    <motor ctrllimited="true" ctrlrange="-0.2 0.2" gear="200"/>
  </default>
  <worldbody>
    <body name="link0" pos="0 0 0.01">
      <joint name="joint0"/>
      <geom name="link0" fromto="0 0 0 0.1 0 0"/>
      <body name="link1" pos="0.1 0 0">
        <joint name="joint1"/>
        <geom name="link1" fromto="0 0 0 0.1 0 0"/>
        <body name="link2" pos="0.1 0 0">
          <joint name="joint2"/>
          <geom name="link2" fromto="0 0 0 0.1 0 0"/>
          <site name="fingertip" pos="0.11 0 0" size="0.01"/>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="motor0" joint="joint0"/>
    <motor name="motor1" joint="joint1"/>
    <motor name="motor2" joint="joint2"/>
  </actuator>
</mujoco>
