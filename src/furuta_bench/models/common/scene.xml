<!-- Shared look of both plants: materials, floor, lights, off-screen buffer, render quality.
     Shadows, MSAA and floor reflections are off: each costs 1.5-10x the frame rate on llvmpipe
     (measured: 20 fps at 640x480 with MSAA and reflection, 73 fps without; benchmarks/). -->
<mujoco>
  <visual>
    <global offwidth="1280" offheight="720"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <rgba haze="0.15 0.25 0.35 1"/>
  </visual>
  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.45 0.55 0.65" rgb2="0.1 0.12 0.15" width="256" height="256"/>
    <texture name="floor" type="2d" builtin="checker" rgb1="0.82 0.80 0.76" rgb2="0.74 0.72 0.68" width="256" height="256"/>
    <material name="floor" texture="floor" texrepeat="8 8"/>
    <material name="housing" rgba="0.10 0.10 0.11 1" specular="0.3" shininess="0.4"/>
    <material name="housing_trim" rgba="0.22 0.22 0.24 1"/>
    <material name="metal" rgba="0.72 0.73 0.75 1" specular="0.6" shininess="0.8"/>
    <material name="dark_metal" rgba="0.30 0.31 0.33 1" specular="0.5" shininess="0.6"/>
    <material name="pendulum_red" rgba="0.80 0.08 0.06 1" specular="0.4" shininess="0.5"/>
    <material name="encoder_blue" rgba="0.12 0.30 0.62 1"/>
  </asset>
  <worldbody>
    <light name="key" pos="0.6 -0.8 1.6" dir="-0.35 0.45 -1" diffuse="0.7 0.7 0.7" castshadow="false"/>
    <light name="fill" pos="-0.8 0.5 1.2" dir="0.5 -0.3 -1" diffuse="0.3 0.3 0.3" castshadow="false"/>
    <geom name="floor" type="plane" size="2 2 0.01" material="floor" contype="0" conaffinity="0"/>
  </worldbody>
</mujoco>
