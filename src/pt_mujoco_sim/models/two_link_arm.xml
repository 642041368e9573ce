<!-- A two-link planar arm under gravity (hinges about y; q = 0 points both links along +x,
     horizontal): link 1 of 0.5 m, 1 kg, centre of mass at 0.25 m; link 2 of 0.4 m, 0.5 kg,
     centre of mass at 0.2 m; each a slender rod (I = m L^2 / 12 about its centre), viscous
     damping 0.05 N m s per joint, effort-controlled motors of +-20 and +-10 N m.
     two_link_arm.urdf is the same robot.  pt_mujoco_sim's model "two_link_arm". -->
<mujoco model="two_link_arm">
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="link1" pos="0 0 0">
      <joint name="joint1" type="hinge" axis="0 1 0" damping="0.05"/>
      <inertial pos="0.25 0 0" mass="1.0" diaginertia="0.001 0.0208333333333 0.0208333333333"/>
      <body name="link2" pos="0.5 0 0">
        <joint name="joint2" type="hinge" axis="0 1 0" damping="0.05"/>
        <inertial pos="0.2 0 0" mass="0.5" diaginertia="0.0005 0.00666666666667 0.00666666666667"/>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="joint1" joint="joint1" ctrllimited="true" ctrlrange="-20 20"/>
    <motor name="joint2" joint="joint2" ctrllimited="true" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
