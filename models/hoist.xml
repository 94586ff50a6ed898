<!--
  hoist.xml — the mechanism of the hoisting machine (Sokka 2018, KONE MX series), 1:1 roping.

  Physics numbers (masses, inertias, stiffnesses, damping, sheave radius, rope-end heights,
  gravity, time step) are NOT written here: hoisttwin.plant.mujoco_twin.build_spec() sets every one
  of them from HoistParams (one source for every number), and tests/test_mujoco.py proves
  the compiled model matches the parameters. Values below marked "set from params" are
  placeholders that the compiler never sees unchanged. Visual sizes are written here: they do
  not enter the dynamics (inertiafromgeom="false", all geoms are non-colliding visuals except
  the buffer strikers and pads, which touch only through the explicit contact pairs below,
  and only in runs with buffers: build_spec enables contacts then).

  Coordinates match the analytic model (docs/model.md §1):
    frame_z    q1  stator/frame vertical, up +        (slide, k1/c1)
    frame_tilt q2  stator/frame rotation              (hinge, k2/c2)
    sheave     q3  rotor/sheave rotation, + lifts car  (hinge, absolute: sibling of the stator)
    car_z      q4  car position, up +                  (slide)
    cw_z       q5  counterweight position, DOWN +      (slide, axis -z)
-->
<mujoco model="hoist">
  <compiler angle="radian" inertiafromgeom="false" autolimits="true"/>

  <option timestep="1e-4" integrator="Euler">
    <!-- No contacts unless the pit buffers act (build_spec enables them for runs with buffers);
         energy off (the twin integrates its own energy terms). -->
    <flag contact="disable" energy="disable"/>
  </option>

  <default>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" density="0"/>
    </default>
    <!-- Buffer strikers and pads: no collisions of their own (contype/conaffinity 0); they
         touch only through the explicit <pair>s, whose solref/solimp build_spec sets from
         [buffers] (docs/events_model.md §3). Group 3: hidden in the default view. -->
    <default class="buffer">
      <geom contype="0" conaffinity="0" group="3" density="0" rgba="0.9 0.6 0.1 1"/>
    </default>
    <default class="rope">
      <tendon width="0.012" rgba="0.15 0.15 0.15 1"/>
    </default>
  </default>

  <asset>
    <material name="steel" rgba="0.55 0.57 0.6 1" specular="0.6" shininess="0.6"/>
    <material name="stator" rgba="0.20 0.35 0.60 1"/>
    <material name="sheave" rgba="0.70 0.70 0.72 1" specular="0.8"/>
    <material name="spoke" rgba="0.85 0.25 0.15 1"/>
    <material name="car" rgba="0.85 0.82 0.72 1"/>
    <material name="counterweight" rgba="0.35 0.35 0.38 1"/>
  </asset>

  <worldbody>
    <!-- The machine sits on rubber pads; its body only slides (q1). Gravity on the machine is
         compensated (gravcomp=1) because the thesis' q1 = 0 is the support without gravity on
         the frame (docs/model.md §1): only rope tensions load the pads. -->
    <body name="machine" pos="0 0 0" gravcomp="1">
      <joint name="frame_z" type="slide" axis="0 0 1"/>
      <!-- Rope departure points on the sheave rim (x = ∓r): move with q1, do not rotate. -->
      <site name="rope_car_top" pos="0 0 0" size="0.01"/>
      <site name="rope_cw_top" pos="0 0 0" size="0.01"/>
      <geom name="machine_base" class="visual" type="box" pos="0 0 -0.45" size="0.45 0.35 0.05"
            material="steel"/>

      <!-- The stator's mass is split evenly between this sliding body and the tilting stator
           body below (MuJoCo needs mass on every moving body); the q1 mass is their sum. -->
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>  <!-- set from params -->
      <body name="stator" gravcomp="1">
        <joint name="frame_tilt" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>  <!-- set from params -->
        <geom name="stator_housing" class="visual" type="cylinder" pos="0 0.22 0"
              euler="1.5707963 0 0" size="0.33 0.06" material="stator"/>
        <geom name="stator_leg" class="visual" type="box" pos="0 0.22 -0.24" size="0.22 0.05 0.18"
              material="stator"/>
        <geom name="stator_tilt_mark" class="visual" type="box" pos="0.3 0.29 0"
              size="0.12 0.01 0.012" rgba="1 0.8 0 1"/>
      </body>

      <body name="sheave" gravcomp="1">
        <joint name="sheave" type="hinge" axis="0 1 0"/>
        <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>  <!-- set from params -->
        <!-- Radius set from params (sheave_radius_m); spokes make the rotation visible. -->
        <geom name="sheave_disc" class="visual" type="cylinder" euler="1.5707963 0 0"
              size="0.2 0.12" material="sheave"/>
        <geom name="sheave_spoke_a" class="visual" type="box" pos="0 -0.125 0"
              size="0.19 0.006 0.02" material="spoke"/>
        <geom name="sheave_spoke_b" class="visual" type="box" pos="0 -0.125 0"
              size="0.02 0.006 0.19" material="spoke"/>
      </body>
    </body>

    <!-- Car: the body frame is the rope end; the cabin hangs below it. simple="false": its mass
         changes every step with the rope mass, and a "simple" body would keep the compile-time
         inertia (dof_M0) while gravity followed the new mass (docs/model.md §8). -->
    <body name="car" pos="0 0 0" simple="false">
      <joint name="car_z" type="slide" axis="0 0 1"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>  <!-- set from params -->
      <site name="rope_car_bottom" pos="0 0 0" size="0.02"/>
      <geom name="car_cabin" class="visual" type="box" pos="-0.75 0 -1.15" size="0.7 0.65 1.1"
            material="car"/>
      <geom name="car_crosshead" class="visual" type="box" pos="-0.4 0 -0.02" size="0.4 0.08 0.04"
            material="steel"/>
      <!-- Striker of the car buffer: a sphere centred on the rope end (radius set here; the
           pad's height accounts for it). -->
      <geom name="car_striker" class="buffer" type="sphere" size="0.05"/>
    </body>

    <!-- Counterweight: q5 positive DOWN (slide axis -z), as the thesis. -->
    <body name="counterweight" pos="0 0 0" simple="false">
      <joint name="cw_z" type="slide" axis="0 0 -1"/>
      <inertial pos="0 0 0" mass="1" diaginertia="1 1 1"/>  <!-- set from params -->
      <site name="rope_cw_bottom" pos="0 0 0" size="0.02"/>
      <geom name="cw_block" class="visual" type="box" pos="0.2 0 -0.85" size="0.18 0.45 0.8"
            material="counterweight"/>
      <geom name="cw_striker" class="buffer" type="sphere" size="0.05"/>
    </body>
    <!-- Buffer pads in the pit: planes (one contact each with the striker sphere), height set
         from params (runby below the landing level of the car / counterweight). -->
    <geom name="car_buffer" class="buffer" type="plane" size="0.3 0.3 0.02" pos="0 0 0"/>
    <geom name="cw_buffer" class="buffer" type="plane" size="0.3 0.3 0.02" pos="0 0 0"/>
  </worldbody>

  <tendon>
    <!-- The rope–sheave coupling is NOT written here: it is one swappable element in Python
         (hoisttwin.plant.ropes.NoSlipCoupling.install) that adds two fixed tendons, "rope_car" and
         "rope_cw", whose lengths are the rope elongations e_car = q1 + r·q3 − q4 and
         e_cw = q1 − r·q3 + q5 (springlength 0; stiffness E·A/L and damping 1e-4·E·A/L follow
         the car position every step). A rope-slip study installs its own coupling instead. -->
    <!-- Motor air gap: torque acts on the rotor (+) and reacts on the stator (−). -->
    <fixed name="motor_gap">
      <joint joint="sheave" coef="1"/>
      <joint joint="frame_tilt" coef="-1"/>
    </fixed>
    <!-- Drawn ropes: spatial tendons between the rim sites and the rope ends. They carry no
         force (no stiffness, damping or actuator); they only show the geometry. -->
    <spatial name="rope_car_drawn" class="rope">
      <site site="rope_car_top"/>
      <site site="rope_car_bottom"/>
    </spatial>
    <spatial name="rope_cw_drawn" class="rope">
      <site site="rope_cw_top"/>
      <site site="rope_cw_bottom"/>
    </spatial>
  </tendon>

  <contact>
    <!-- Frictionless (condim 1) unilateral contacts; solref/solimp set from [buffers]. -->
    <pair name="car_buffer_contact" geom1="car_striker" geom2="car_buffer" condim="1"/>
    <pair name="cw_buffer_contact" geom1="cw_striker" geom2="cw_buffer" condim="1"/>
  </contact>

  <actuator>
    <!-- Speed loop, eq. (13): τ·dM/dt = Km·(ω_ref − ω) − M. The Python callback writes
         ctrl = Km·(ω_ref − ω); the filter state (act) is M. actearly: the force uses the
         updated M, without the one-step delay that makes this loop diverge (docs/model.md §8).
         dynprm[0] = τ set from params. -->
    <general name="motor" tendon="motor_gap" dyntype="filterexact" dynprm="1e-3"
             gaintype="fixed" gainprm="1" biastype="none" actearly="true"/>
    <!-- Balance torque M_bal = r·g·(m2 − m3) (+ error), from the current masses. -->
    <general name="balance" tendon="motor_gap" dyntype="none" gaintype="fixed" gainprm="1"
             biastype="none"/>
  </actuator>
</mujoco>
