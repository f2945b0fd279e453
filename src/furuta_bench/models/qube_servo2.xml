<!-- Quanser QUBE-Servo 2 with the rotary pendulum module.

     Contract (other tools load this file directly):
       joint "arm"      theta, hinge about +z (counter-clockwise seen from above)
       joint "pendulum" alpha, hinge about the arm's outward axis; 0 = upright; positive when a
                        positive arm acceleration makes the pendulum lag (seed 001 eq. (2))
       actuator "motor" ctrl = motor voltage in volts, limited to +-V_max
       keyframes "upright" and "hanging"; cameras "front" and "side"

     Every number equals furuta_bench.devices.furuta.params.QUBE_SERVO2 (tests/test_params.py reads
     them back from the compiled model); sources and choices are in models/README.md. Change
     parameters through furuta_bench.models.load_model(overrides=...), never by editing copies.
     Inertias are explicit (inertiafromgeom="false"): the geoms are for looks only. -->
<mujoco model="qube_servo2">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <include file="common/scene.xml"/>

  <worldbody>
    <camera name="front" pos="0.42 -0.30 0.30" xyaxes="0.6196 0.7849 0 -0.2735 0.2159 0.9373"/>
    <camera name="side" pos="0.05 -0.45 0.20" xyaxes="1 0 0 0 0.1750 0.9846"/>
    <!-- the 102 mm QUBE cube; the motor axis is its vertical centre line -->
    <geom name="housing" type="box" pos="0 0 0.051" size="0.051 0.051 0.051" material="housing"/>
    <geom name="top_plate" type="box" pos="0 0 0.1035" size="0.049 0.049 0.0015" material="housing_trim"/>
    <body name="arm" pos="0 0 0.14">
      <joint name="arm" type="hinge" axis="0 0 1" damping="0.0003" stiffness="0.00093" springref="0" frictionloss="0"/>
      <!-- Quanser's Jr = mr Lr^2 / 12 taken as the arm's inertia about the motor axis (README) -->
      <inertial pos="0 0 0" mass="0.095" diaginertia="1e-07 5.719791666666668e-05 5.719791666666668e-05"/>
      <geom name="shaft" type="cylinder" fromto="0 0 -0.036 0 0 -0.01" size="0.003" material="metal"/>
      <geom name="arm_bar" type="box" pos="0.0425 0 0" size="0.0425 0.007 0.004" material="metal"/>
      <geom name="encoder" type="cylinder" fromto="0.079 0 0 0.095 0 0" size="0.011" material="encoder_blue"/>
      <body name="hub" pos="0 0 0">
        <!-- module attachment hub, mh = 0.0106 kg, rh = 0.0111 m: J_hub about the axis -->
        <inertial pos="0 0 0" mass="0.0106" diaginertia="3.6e-07 3.6e-07 6e-07"/>
        <geom name="hub" type="cylinder" fromto="0 0 -0.035 0 0 -0.005" size="0.0111" material="dark_metal"/>
      </body>
      <body name="pendulum" pos="0.085 0 0">
        <joint name="pendulum" type="hinge" axis="1 0 0" damping="6e-05"/>
        <inertial pos="0 0 0.0645" mass="0.024" diaginertia="3.3282e-05 3.3282e-05 2.7648e-07"/>
        <geom name="pendulum_rod" type="capsule" fromto="0.012 0 0 0.012 0 0.129" size="0.0048" material="pendulum_red"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- tau = kt (V - km dtheta) / Rm; armature = rotor inertia Jm -->
    <dcmotor name="motor" joint="arm" resistance="8.4" motorconst="0.042 0.042" gear="1"
             armature="4e-06" ctrlrange="-10 10"/>
  </actuator>

  <keyframe>
    <key name="upright" qpos="0 0"/>
    <key name="hanging" qpos="0 3.141592653589793"/>
  </keyframe>
</mujoco>
