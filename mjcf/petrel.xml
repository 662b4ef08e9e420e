<!--
  PETREL hybrid-driven underwater glider: structure of the vehicle (bodies, joints,
  actuators, cameras, visual geometry). Masses, inertias, positions of the internal
  masses, actuator ranges and servo gains are set from petrel.yaml by
  petrel_mj.model.build_spec (MjSpec); the numbers written here are placeholders.

  MuJoCo body frame: x forward, y port, z up; origin at the centre of buoyancy.
  The paper's body frame (x forward, y up, z starboard) maps as paper (x, y, z) =
  MuJoCo (x, z, -y). Hydrodynamic, buoyancy, bladder and propeller forces are not
  in this file: the passive-force hook of petrel_mj.hook applies them.
-->
<mujoco model="petrel">
  <compiler angle="radian" autolimits="true"/>

  <default>
    <default class="petrel">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
      <site group="3" size="0.02"/>
      <default class="fin">
        <geom type="box" size="0.07 0.12 0.008" rgba="0.95 0.45 0.1 1"/>
        <joint type="hinge" limited="true" range="-0.79 0.79" armature="0.01" damping="0"/>
      </default>
      <default class="internal">
        <geom type="sphere" size="0.05" rgba="0.3 0.3 0.35 1" group="2"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="hull" rgba="0.92 0.9 0.2 1" specular="0.5" shininess="0.6"/>
    <material name="wing" rgba="0.15 0.15 0.18 1"/>
    <material name="prop" rgba="0.2 0.2 0.22 1"/>
  </asset>

  <worldbody>
    <body name="hull" childclass="petrel">
      <freejoint name="root"/>
      <inertial pos="0 0 0" mass="100" fullinertia="1 80 80 0 0 0"/>
      <site name="cb" pos="0 0 0"/>
      <site name="bladder" pos="1.3 0 0" rgba="0.2 0.6 1 1" size="0.04"/>
      <geom name="hull" type="capsule" fromto="-1.45 0 0 1.4 0 0" size="0.11" material="hull"/>
      <geom name="nose" type="sphere" pos="1.3 0 0" size="0.1" material="hull"/>
      <geom name="wing" type="box" pos="-0.05 0 0" size="0.12 0.65 0.01" material="wing"/>
      <camera name="chase" mode="trackcom" pos="-7 -4 2.5" xyaxes="0.4961 -0.8682 0 0.2572 0.1469 0.9551"/>
      <camera name="side" mode="trackcom" pos="0 -12 0" xyaxes="1 0 0 0 0 1"/>
      <camera name="top" mode="trackcom" pos="0 0 15" xyaxes="1 0 0 0 1 0"/>

      <body name="roll_mass" pos="0.63 0 0">
        <joint name="roll" type="hinge" axis="1 0 0" range="-1.5708 1.5708"/>
        <inertial pos="0 0 0.045" mass="1" diaginertia="0.001 0.001 0.001"/>
        <geom class="internal" pos="0 0 0.045"/>
      </body>
      <body name="pitch_mass" pos="0.5 0 0">
        <joint name="pitch_shift" type="slide" axis="1 0 0" range="-0.2 0.2"/>
        <inertial pos="0 0 0" mass="1" diaginertia="0.001 0.001 0.001"/>
        <geom class="internal" type="cylinder" size="0.08 0.1" euler="0 1.5708 0"/>
      </body>

      <body name="elevator_port" pos="-1.3 0.2 0">
        <joint name="elevator_port" class="fin" axis="0 1 0"/>
        <geom name="elevator_port" class="fin"/>
      </body>
      <body name="elevator_stbd" pos="-1.3 -0.2 0">
        <joint name="elevator_stbd" class="fin" axis="0 1 0"/>
        <geom name="elevator_stbd" class="fin"/>
      </body>
      <body name="rudder_top" pos="-1.3 0 0.2">
        <joint name="rudder_top" class="fin" axis="0 0 1"/>
        <geom name="rudder_top" class="fin" size="0.07 0.008 0.12"/>
      </body>
      <body name="rudder_bottom" pos="-1.3 0 -0.2">
        <joint name="rudder_bottom" class="fin" axis="0 0 1"/>
        <geom name="rudder_bottom" class="fin" size="0.07 0.008 0.12"/>
      </body>
      <body name="propeller" pos="-1.6 0 0">
        <joint name="propeller" type="hinge" axis="1 0 0" limited="false" armature="0.001"/>
        <geom name="prop_blade_a" type="box" size="0.01 0.09 0.015" material="prop"/>
        <geom name="prop_blade_b" type="box" size="0.01 0.015 0.09" material="prop"/>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- common and differential modes of each fin pair: one actuator per control -->
    <fixed name="elevator">
      <joint joint="elevator_port" coef="0.5"/>
      <joint joint="elevator_stbd" coef="0.5"/>
    </fixed>
    <fixed name="elevator_split" springlength="0 0">
      <joint joint="elevator_port" coef="0.5"/>
      <joint joint="elevator_stbd" coef="-0.5"/>
    </fixed>
    <fixed name="rudder">
      <joint joint="rudder_top" coef="0.5"/>
      <joint joint="rudder_bottom" coef="0.5"/>
    </fixed>
    <fixed name="rudder_split" springlength="0 0">
      <joint joint="rudder_top" coef="0.5"/>
      <joint joint="rudder_bottom" coef="-0.5"/>
    </fixed>
  </tendon>

  <actuator>
    <!-- Table I controls, in this order. dB and n carry no MuJoCo force of their own:
         the hydro hook reads their ctrl (bladder force, propeller thrust and torque);
         the propeller servo only spins the propeller joint. -->
    <general name="dB" site="bladder" gainprm="0" biasprm="0 0 0" ctrlrange="-7 7"/>
    <position name="dlp" joint="pitch_shift" kp="1" ctrlrange="-0.2 0.2"/>
    <position name="delta_r" joint="roll" kp="1" ctrlrange="-1.5708 1.5708"/>
    <velocity name="n" joint="propeller" kv="1" gear="0.15915494309189535" ctrlrange="-17 17"/>
    <position name="delta_h" tendon="elevator" kp="1" ctrlrange="-0.7854 0.7854"/>
    <position name="delta_v" tendon="rudder" kp="1" ctrlrange="-0.7854 0.7854"/>
  </actuator>
</mujoco>
