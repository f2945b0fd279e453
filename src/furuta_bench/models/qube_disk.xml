<!-- Quanser QUBE-Servo 2 with the inertia disk module.

     Contract (other tools load this file directly):
       joint "disk"     the disk angle, hinge about +z (counter-clockwise seen from above)
       actuator "motor" ctrl = motor voltage in volts, limited to +-V_max
       keyframe "rest"; cameras "front" and "top"
       geom "disk_mark" a red bar on the disk's top face, so that a video shows it turning

     Every number equals furuta_bench.devices.qube_disk_params.QUBE_DISK (tests/test_qube_disk.py
     reads them back from the compiled model); sources are in models/README.md, section
     "QUBE-Servo 2 inertia disk". Change parameters through MjSpec
     (furuta_bench.devices.qube_disk_mjcf.apply_params), never by editing copies.
     Inertias are explicit (inertiafromgeom="false"): the geoms are for looks only. -->
<mujoco model="qube_disk">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <include file="common/scene.xml"/>

  <worldbody>
    <camera name="front" pos="0.16 -0.16 0.22" xyaxes="0.7071 0.7071 0 -0.3204 0.3204 0.8915"/>
    <camera name="top" pos="0 0 0.30" xyaxes="1 0 0 0 1 0"/>
    <!-- the 102 mm QUBE cube; the motor axis is its vertical centre line -->
    <geom name="housing" type="box" pos="0 0 0.051" size="0.051 0.051 0.051" material="housing"/>
    <geom name="top_plate" type="box" pos="0 0 0.1035" size="0.049 0.049 0.0015" material="housing_trim"/>
    <body name="disk" pos="0 0 0.12">
      <joint name="disk" type="hinge" axis="0 0 1" damping="0"/>
      <!-- uniform disk md = 0.053 kg, rd = 0.0248 m: J_disk = md rd^2 / 2 about the axis -->
      <inertial pos="0 0 0" mass="0.053" diaginertia="9.779e-06 9.779e-06 1.629856e-05"/>
      <geom name="shaft" type="cylinder" fromto="0 0 -0.016 0 0 -0.005" size="0.003" material="metal"/>
      <geom name="disk" type="cylinder" fromto="0 0 -0.005 0 0 0.005" size="0.0248" material="metal"/>
      <geom name="disk_mark" type="box" pos="0.0124 0 0.0055" size="0.0110 0.0025 0.0006" material="pendulum_red"/>
      <body name="hub" pos="0 0 0">
        <!-- module attachment hub, mh = 0.0106 kg, rh = 0.0111 m: J_hub about the axis -->
        <inertial pos="0 0 0" mass="0.0106" diaginertia="3.6e-07 3.6e-07 6e-07"/>
        <geom name="hub" type="cylinder" fromto="0 0 -0.015 0 0 -0.005" size="0.0111" material="dark_metal"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <!-- tau = kt (V - km dtheta) / Rm; armature = rotor inertia Jm -->
    <dcmotor name="motor" joint="disk" resistance="8.4" motorconst="0.042 0.042" gear="1"
             armature="4e-06" ctrlrange="-10 10"/>
  </actuator>

  <keyframe>
    <key name="rest" qpos="0"/>
  </keyframe>
</mujoco>
