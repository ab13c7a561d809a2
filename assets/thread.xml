<!--
  A thread on a table, seen from above, grasped by a mocap gripper.

  This is the scene of the MuJoCo backend (mjthread/backends/mujoco_scene.py loads it with
  dm_control's PyMJCF and writes the options of MujocoConfig into it; the values below are
  those defaults). Units: field units (the field is [-1, 1]^2), kilograms, seconds.

  - The cable is a MuJoCo 4 1D flexcomp (a discrete elastic rod): n vertex bodies with three
    slide joints each, an inextensibility constraint on every edge, bending and twist.
  - The table is a plane; a rim of four boxes around the field [-1, 1]^2 is its edge, taller
    than the lift height, so the thread cannot leave the field (the kinematic backend's wall).
    The rim is frictionless (condim 1; priority makes its contacts take the rim's condim): with
    friction a vertex pushed against it could stay propped up on the wall.
  - The camera looks straight down, orthographic, and covers exactly [-1, 1]^2: image row 0 is
    y = +1, column 0 is x = -1 (the project's grid convention).
  - The gripper is a mocap body; the weld "grab" ties it to one vertex body (chosen per
    simulation at run time) with an explicit identity relpose, so grasping does not jump.
-->
<mujoco model="thread">
  <option timestep="0.005" integrator="discrete" solver="Newton" cone="elliptic" impratio="10"/>
  <visual>
    <global offwidth="1024" offheight="1024"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.5 0.5 0.5" diffuse="0.4 0.4 0.4" specular="0 0 0"/>
  </visual>
  <asset>
    <texture name="cloth" type="2d" builtin="checker" rgb1="0.20 0.23 0.28" rgb2="0.17 0.20 0.25" width="256" height="256"/>
    <material name="table" texture="cloth" texrepeat="24 24" texuniform="false"/>
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true" diffuse="0.5 0.5 0.5"/>
    <geom name="table" type="plane" size="1.2 1.2 0.1" material="table" condim="6" friction="0.5 0.005 0.01"/>
    <geom name="rim_east" type="box" pos="1.1 0 0.15" size="0.1 1.2 0.15" rgba="0.4 0.3 0.2 1" condim="1" priority="1"/>
    <geom name="rim_west" type="box" pos="-1.1 0 0.15" size="0.1 1.2 0.15" rgba="0.4 0.3 0.2 1" condim="1" priority="1"/>
    <geom name="rim_north" type="box" pos="0 1.1 0.15" size="1.0 0.1 0.15" rgba="0.4 0.3 0.2 1" condim="1" priority="1"/>
    <geom name="rim_south" type="box" pos="0 -1.1 0.15" size="1.0 0.1 0.15" rgba="0.4 0.3 0.2 1" condim="1" priority="1"/>
    <camera name="top" pos="0 0 2" xyaxes="1 0 0 0 1 0" projection="orthographic" fovy="2"/>
    <body name="gripper" mocap="true" pos="0 0 -1">
      <geom name="gripper" type="sphere" size="0.025" group="3" contype="0" conaffinity="0" rgba="0.9 0.3 0.2 0.8"/>
    </body>
    <flexcomp name="thread" type="grid" dim="1" count="32 1 1" spacing="0.041666666666666664 1 1"
              pos="0 0 0.01" radius="0.01" mass="0.05" rgba="0.95 0.9 0.75 1">
      <contact selfcollide="none" condim="6" friction="0.5 0.005 0.01" solref="0.01 1"/>
      <edge equality="true" solref="0.002 1"/>
      <elasticity young="0" poisson="0.3" damping="0.05"/>
    </flexcomp>
  </worldbody>
  <equality>
    <weld name="grab" body1="gripper" body2="thread_0" relpose="0 0 0 1 0 0 0" active="false" solref="0.01 1"/>
  </equality>
</mujoco>
