<!-- Quanser SRV02 rotary servo (high-gear configuration) with the ROTPEN rotary pendulum.

     Same contract as qube_servo2.xml: joints "arm" (theta, +z, CCW from above) and "pendulum"
     (alpha, 0 = upright, sign of seed 000 eq. (1)), actuator "motor" (ctrl = volts, +-V_max),
     keyframes "upright" and "hanging", cameras "front" and "side".

     Every number equals furuta_bench.devices.furuta.params.SRV02_ROTPEN (tests read them back); sources and
     choices are in models/README.md. The servo stands on a pedestal so the 337 mm pendulum can
     hang freely. -->
<mujoco model="srv02_rotpen">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <include file="common/scene.xml"/>

  <worldbody>
    <camera name="front" pos="0.95 -0.70 0.75" xyaxes="0.6269 0.7791 0 -0.2627 0.2114 0.9414"/>
    <camera name="side" pos="0.10 -1.10 0.45" xyaxes="1 0 0 0 0.0905 0.9959"/>
    <geom name="pedestal" type="cylinder" fromto="0 0 0 0 0 0.24" size="0.03" material="dark_metal"/>
    <geom name="housing" type="box" pos="0.02 0 0.29" size="0.062 0.045 0.05" material="housing"/>
    <geom name="gear_cover" type="box" pos="0.02 0 0.3425" size="0.06 0.043 0.0025" material="metal"/>
    <body name="arm" pos="0 0 0.37">
      <joint name="arm" type="hinge" axis="0 0 1" damping="0.015" stiffness="0" springref="0" frictionloss="0"/>
      <inertial pos="0.0619 0 0" mass="0.257" diaginertia="1e-05 0.0009982910141666669 0.0009982910141666669"/>
      <geom name="arm_bar" type="box" pos="0.083 0 0" size="0.1405 0.0125 0.003" material="metal"/>
      <geom name="encoder" type="cylinder" fromto="0.200 0 0.006 0.232 0 0.006" size="0.014" material="housing_trim"/>
      <body name="hub" pos="0 0 0">
        <!-- external gear train J24 + 2 J72 + J120 of config_srv02.m, seen at the load -->
        <inertial pos="0 0 -0.03" mass="0.148" diaginertia="3.1693485e-05 3.1693485e-05 5.2822475e-05"/>
        <geom name="load_gear" type="cylinder" fromto="0 0 -0.027 0 0 -0.021" size="0.03175" material="dark_metal"/>
        <geom name="load_shaft" type="cylinder" fromto="0 0 -0.025 0 0 -0.003" size="0.005" material="metal"/>
      </body>
      <body name="pendulum" pos="0.216 0 0.006">
        <joint name="pendulum" type="hinge" axis="1 0 0" damping="0.0024"/>
        <inertial pos="0 0 0.156" mass="0.127" diaginertia="0.0012 0.0012 1.46304e-06"/>
        <geom name="pendulum_rod" type="capsule" fromto="0.022 0 -0.02 0.022 0 0.317" size="0.0048" material="metal"/>
        <geom name="pendulum_clamp" type="box" pos="0.022 0 0" size="0.008 0.012 0.015" material="housing_trim"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- tau = eta_g Kg eta_m kt (V - Kg km dtheta) / Rm (seed 000 eq. (2)) as a dcmotor:
         motorconst K = km, gear = Kg, resistance = Rm km / (eta_g eta_m kt) = 2.6 / 0.621
         (folds the efficiencies into the law; exact, see models/README.md);
         armature = rotor inertia Jm, reflected by MuJoCo as Kg^2 Jm -->
    <dcmotor name="motor" joint="arm" resistance="4.186795491143317" motorconst="0.00768 0.00768" gear="70"
             armature="3.9e-07" ctrlrange="-10 10"/>
  </actuator>

  <keyframe>
    <key name="upright" qpos="0 0"/>
    <key name="hanging" qpos="0 3.141592653589793"/>
  </keyframe>
</mujoco>
