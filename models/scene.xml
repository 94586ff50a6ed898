<!--
  scene.xml — the world around the mechanism: shaft, landings, doors, pit floor, lights, cameras.
  It includes hoist.xml and adds nothing that moves. World origin: the sheave axis at the top
  of the shaft; z up; the shaft is open towards -y (a cut-away, where the cameras stand).

  This file holds the fixed geometry: plan positions and sizes, the top of the shaft (the back
  wall's top edge, z = 1), materials, lights and cameras. Every height that depends on the
  machine is placed by hoisttwin.plant.scene.place_scene() (called by
  hoisttwin.plant.mujoco_twin.build_spec(scene=True)) from the rope lengths in HoistParams:
  landings, their marks and doors, the pit floor 1.5 m below the bottom landing, the walls down
  to it, the mid-shaft cameras. It also adds what MJCF cannot add here (the "car" camera on the
  car body, the sheave's index spoke) and what the travel sets (the labelled height marks).
  The heights below are those place_scene() computes for the thesis' 5 m + 49.7 m rope layout,
  so this file alone shows the thesis shaft. Changes: CHANGELOG.md.

  Plan view (x across the shaft, thesis geometry, r = 0.2 m):
    x = -3.0 … -1.8   landings (slab edge 0.15 m clear of the car)
    x = -1.65 … -0.25 car cabin (rope on its crosshead at x = -r)
    x = 0.22 … 0.58   counterweight (rope at x = +r)
    x = -3.05, 1.05   side walls;  y = 1.1 back wall
  Levels (thesis): car floor at the top landing z = -7.25, bottom landing -56.95, pit -58.45.
-->
<mujoco model="hoist scene">
  <include file="hoist.xml"/>

  <visual>
    <global offwidth="1920" offheight="1080" azimuth="120" elevation="-15"/>
    <!-- No shadows, no multisampling: both multiply the cost of software (llvmpipe) rendering
         (docs/model.md §8). -->
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.18 0.18 0.18" diffuse="0.3 0.3 0.3" specular="0.05 0.05 0.05"/>
    <!-- Clip planes are fractions of the model extent (≈ 59 m): 0.002·59 = 0.12 m (the machine
         close-up stands 1.9 m away) to 4·59 = 236 m (the overview stands ≈ 95 m away). -->
    <map znear="0.002" zfar="4"/>
    <rgba fog="0 0 0 1"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.30 0.33 0.38"
             rgb2="0.08 0.09 0.11" width="64" height="384"/>
    <!-- Concrete formwork panels: low-contrast checker of 1 m squares on the wall faces
         (planes; texuniform: texrepeat per metre). It shows motion past the car camera. -->
    <texture name="panels" type="2d" builtin="checker" rgb1="0.72 0.73 0.75"
             rgb2="0.665 0.675 0.695" width="64" height="64"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.32 0.33 0.35" rgb2="0.26 0.27 0.29"
             width="256" height="256"/>
    <material name="pit" texture="grid" texrepeat="4 4"/>
    <material name="wall" rgba="0.6 0.61 0.63 1"/>
    <material name="panels" texture="panels" texuniform="true" texrepeat="1 1"/>
    <material name="beam" rgba="0.45 0.47 0.50 1"/>
    <material name="landing" rgba="0.55 0.45 0.30 1"/>
    <material name="door" rgba="0.42 0.46 0.52 1" specular="0.3"/>
    <material name="mark" rgba="0.95 0.85 0.10 1"/>
  </asset>

  <worldbody>
    <!-- Directional lights light a 57 m shaft evenly (no attenuation with depth); key from
         the front left and above, fill from the front right. -->
    <light name="key" type="directional" dir="0.35 0.75 -0.55" diffuse="0.45 0.45 0.43"
           specular="0.1 0.1 0.1" castshadow="false"/>
    <light name="fill" type="directional" dir="-0.6 0.7 0.2" diffuse="0.2 0.21 0.23"
           specular="0 0 0" castshadow="false"/>

    <geom name="pit_floor" class="visual" type="plane" pos="0 0 -58.45" size="3 3 0.1"
          material="pit"/>
    <!-- Back wall from x = -3.05 to 1.05 (pos -1.0 ± 2.05), from the top of the shaft at z = 1
         (fixed here) down to the pit floor (place_scene). -->
    <geom name="back_wall" class="visual" type="box" pos="-1.0 1.1 -28.725"
          size="2.05 0.05 29.725" material="wall"/>
    <!-- Wall faces: one-sided planes (a camera outside the shaft sees through a side wall;
         the shaft is a cut-away). Plane size = half-extents along its local x and y; the
         rotation from z to the normal puts local y along world z for the back face and local
         x along world z for the side faces. place_scene gives them the back wall's height.
         Group 2 (hoisttwin.plant.scene.PANEL_GROUP): the renderer hides them in the small
         whole-shaft strip. -->
    <geom name="back_wall_face" class="visual" group="2" type="plane" pos="-1.0 1.049 -28.725"
          zaxis="0 -1 0" size="2.05 29.725 1" material="panels"/>
    <geom name="wall_left" class="visual" group="2" type="plane" pos="-3.05 0 -28.725"
          zaxis="1 0 0" size="29.725 1.1 1" material="panels"/>
    <geom name="wall_right" class="visual" group="2" type="plane" pos="1.05 0 -28.725"
          zaxis="-1 0 0" size="29.725 1.1 1" material="panels"/>
    <!-- Landings: slab x = -3.0 … -1.8 (pos -2.4 ± 0.6) with its top at the floor level; the
         yellow mark is the floor level at the slab's shaft edge (x = -1.8 - 0.04 = -1.84), on
         its front face; the door (2.1 m high) stands on the floor level, on the back wall
         behind the middle of the slab, just in front of the height marks (y = 1.046). -->
    <geom name="landing_top" class="visual" type="box" pos="-2.4 0 -7.35" size="0.6 0.9 0.1"
          material="landing"/>
    <geom name="landing_top_mark" class="visual" type="box" pos="-1.84 -0.9 -7.23"
          size="0.04 0.02 0.02" material="mark"/>
    <geom name="landing_top_door" class="visual" type="box" pos="-2.4 1.036 -6.2"
          size="0.45 0.01 1.05" material="door"/>
    <geom name="landing_bottom" class="visual" type="box" pos="-2.4 0 -57.05"
          size="0.6 0.9 0.1" material="landing"/>
    <geom name="landing_bottom_mark" class="visual" type="box" pos="-1.84 -0.9 -56.93"
          size="0.04 0.02 0.02" material="mark"/>
    <geom name="landing_bottom_door" class="visual" type="box" pos="-2.4 1.036 -55.9"
          size="0.45 0.01 1.05" material="door"/>
    <geom name="machine_beam" class="visual" type="box" pos="0 0 -0.55" size="0.9 0.5 0.05"
          material="beam"/>

    <!-- overview: the whole shaft in perspective, from the front right; place_scene keeps its
         horizontal bearing from the back wall's centre line (x = -1.0) and sets its distance
         and aim so the whole shaft fits (fovy 38°, 8 % margin).
         machine: close-up from the front right (look-at 0 0 -0.1 from 1.1 -1.5 0.45).
         follow_car: fixed at mid-shaft (place_scene) 16 m in front, turning to keep the car
         in view.
         shaft: orthographic front view of the whole shaft (place_scene sets its height and
         fovy, the visible height in metres), for the position strip at the left of the frame.
         The "car" camera rides on the car body: place_scene adds it. -->
    <camera name="overview" pos="32.6874 -86.9351 -28.725" xyaxes="0.932 0.361 0 0 0 1"
            fovy="38"/>
    <camera name="machine" pos="1.1 -1.5 0.45" xyaxes="0.806 0.591 0 -0.168 0.229 0.959"
            fovy="45"/>
    <camera name="follow_car" mode="targetbody" target="car" pos="3 -16 -28.725" fovy="30"/>
    <camera name="shaft" projection="orthographic" pos="-1.0 -20 -28.725" xyaxes="1 0 0 0 0 1"
            fovy="60.639"/>
  </worldbody>
</mujoco>
