<!-- A pendulum joint under gravity: a 1 kg point mass (a small sphere's inertia) at 0.5 m
     below a hinge about y, viscous damping 0.05 N m s, effort-controlled (motor, +-10 N m).
     q = 0 hangs down; J = m l^2 + I = 0.25 + 4e-6 kg m^2.  pt_mujoco_sim's model "pendulum". -->
<mujoco model="pendulum">
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81"/>
  <worldbody>
    <body name="bob" pos="0 0 0">
      <joint name="joint1" type="hinge" axis="0 1 0" damping="0.05"/>
      <inertial pos="0 0 -0.5" mass="1.0" diaginertia="4e-6 4e-6 4e-6"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="joint1" joint="joint1" ctrllimited="true" ctrlrange="-10 10"/>
  </actuator>
</mujoco>
