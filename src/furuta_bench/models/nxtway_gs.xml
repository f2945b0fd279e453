<!-- Lego Mindstorms NXT two-wheeled balancing robot (NXTway-GS, Yamamoto 2009).

     Contract (other tools load this file directly):
       frames        x forward, y to the left along the wheel axle, z up; the body frame's origin
                     is the middle of the axle
       joints "x", "y", "z"  slides of the axle's middle in the world frame
       joint "yaw"   phi, hinge about +z, counter-clockwise seen from above
       joint "pitch" psi, hinge about the (yawed) axle +y, positive leaning forward; 0 upright.
                     No roll joint: both wheels stay on the floor (docs/nxt.md)
       joints "wheel_left" (+y side), "wheel_right" (-y side): hinges about +y, angle of each
                     wheel relative to the body (the motor angle of the document); the absolute
                     wheel angle is joint angle + psi, positive rolling forward
       actuators "motor_left", "motor_right": dcmotor, ctrl = motor voltage in volts
       contact       explicit pairs floor / tyre spheres (and floor / chassis after a fall)
       keyframe "upright"; cameras "follow" (keeps its offset to the axle: mode "track", which mj_kinematics moves) and "side"

     Every number equals furuta_bench.devices.nxt_params.NXTWAY_GS; sources are in docs/nxt.md.
     Change parameters through furuta_bench.devices.nxt_mjcf.apply_params (MjSpec), never by
     editing copies. Inertias are explicit (inertiafromgeom="false"); the tyre cylinders are for
     looks, the invisible spheres of radius R make the contact (one point per wheel). -->
<mujoco model="nxtway_gs">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>
  <option timestep="0.001" integrator="RK4" gravity="0 0 -9.81" cone="elliptic" impratio="10">
    <flag autoreset="disable"/>
  </option>
  <include file="common/scene.xml"/>

  <asset>
    <material name="nxt_brick" rgba="0.85 0.85 0.82 1" specular="0.2"/>
    <material name="nxt_tyre" rgba="0.08 0.08 0.08 1"/>
    <material name="nxt_hub" rgba="0.9 0.55 0.05 1"/>
  </asset>

  <worldbody>
    <camera name="side" pos="0 -0.9 0.15" xyaxes="1 0 0 0 0 1"/>
    <body name="body" pos="0 0 0.04">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="yaw" type="hinge" axis="0 0 1"/>
      <joint name="pitch" type="hinge" axis="0 1 0"/>
      <camera name="follow" mode="track" pos="0.45 -0.55 0.3" xyaxes="0.774 0.633 0 -0.22 0.27 0.937"/>
      <!-- M, centre of mass at L above the axle; diaginertia = (J_roll, J_psi, J_phi) -->
      <inertial pos="0 0 0.072" mass="0.6" diaginertia="0.0020168 0.0010368 0.00106"/>
      <geom name="chassis" type="box" pos="0 0 0.072" size="0.02 0.05 0.072" material="nxt_brick" contype="0" conaffinity="0"/>
      <body name="wheel_left" pos="0 0.07 0">
        <joint name="wheel_left" type="hinge" axis="0 1 0" damping="0.0022"/>
        <!-- m; diaginertia = (Jw_diameter, Jw, Jw_diameter) -->
        <inertial pos="0 0 0" mass="0.03" diaginertia="1.2e-05 2.4e-05 1.2e-05"/>
        <geom name="tyre_left" type="cylinder" size="0.04 0.01" zaxis="0 1 0" material="nxt_tyre" contype="0" conaffinity="0"/>
        <geom name="hub_left" type="cylinder" size="0.015 0.0105" zaxis="0 1 0" material="nxt_hub" contype="0" conaffinity="0"/>
        <geom name="spoke_left" type="box" pos="0.02 0 0" size="0.012 0.0106 0.003" material="nxt_hub" contype="0" conaffinity="0"/>
        <geom name="contact_left" type="sphere" size="0.04" group="3" contype="0" conaffinity="0" rgba="0 0 0 0"/>
      </body>
      <body name="wheel_right" pos="0 -0.07 0">
        <joint name="wheel_right" type="hinge" axis="0 1 0" damping="0.0022"/>
        <inertial pos="0 0 0" mass="0.03" diaginertia="1.2e-05 2.4e-05 1.2e-05"/>
        <geom name="tyre_right" type="cylinder" size="0.04 0.01" zaxis="0 1 0" material="nxt_tyre" contype="0" conaffinity="0"/>
        <geom name="hub_right" type="cylinder" size="0.015 0.0105" zaxis="0 1 0" material="nxt_hub" contype="0" conaffinity="0"/>
        <geom name="spoke_right" type="box" pos="0.02 0 0" size="0.012 0.0106 0.003" material="nxt_hub" contype="0" conaffinity="0"/>
        <geom name="contact_right" type="sphere" size="0.04" group="3" contype="0" conaffinity="0" rgba="0 0 0 0"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- friction: sliding mu, torsional, rolling; solref/solimp: see docs/nxt.md (slip <= 1 %) -->
    <pair name="floor_left" geom1="floor" geom2="contact_left" condim="3" friction="1 1 0 0 0" solref="0.002 1" solimp="0.99 0.999 0.0001 0.5 2"/>
    <pair name="floor_right" geom1="floor" geom2="contact_right" condim="3" friction="1 1 0 0 0" solref="0.002 1" solimp="0.99 0.999 0.0001 0.5 2"/>
    <pair name="floor_chassis" geom1="floor" geom2="chassis" condim="3" friction="1 1 0 0 0"/>
  </contact>

  <actuator>
    <!-- tau = Kt (V - Kb w) / Rm on the wheel relative to the body: motorconst = Kb, resistance =
         Rm Kb / Kt (see nxt_mjcf.apply_params); armature = n^2 Jm; ctrlrange = +-V_max -->
    <dcmotor name="motor_left" joint="wheel_left" resistance="9.876719242902208" motorconst="0.468 0.468" gear="1"
             armature="1e-05" ctrlrange="-8.087 8.087"/>
    <dcmotor name="motor_right" joint="wheel_right" resistance="9.876719242902208" motorconst="0.468 0.468" gear="1"
             armature="1e-05" ctrlrange="-8.087 8.087"/>
  </actuator>

  <keyframe>
    <key name="upright" qpos="0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
