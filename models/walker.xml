<!--
  Planar passive-knee walker with arc feet (mjgait).

  Structure only: every mass, inertia, centre of mass, segment length, foot arc,
  toe point, knee lock angle and hip stiffness below is a placeholder that
  mjgait.engines.mujoco.model.build_model() overwrites from WalkerParams through MjSpec
  (one source of truth). The numbers that do belong here are the solver
  settings, the contact model and the purely visual sizes; each is commented.

  Frames: x forward, z up, the walker moves in the x-z plane. Every hinge turns
  about 0 -1 0, so a positive angle moves the distal end forward (+x), the sign
  convention of the whole package (README, "The model"). hip = thigh angle from the vertical; knee = shank - thigh
  (= -knee flexion); ankle = foot - shank (locked at 0).
  qpos0 = 0: hip at the origin (rootz is the hip height), legs straight down.
-->
<mujoco model="walker">
  <compiler angle="radian" autolimits="true" inertiafromgeom="false"/>

  <!--
    timestep 1e-4 s (mjgait.engines.mujoco.model.build_model may override it; the lock and
    contact solref below are then rescaled with it, see there): the event
    localisation sub-steps to each crossing, and the remaining difference to the
    analytic model is the integrator's first-order error, about 1e-4 in the
    section state at this dt.
    integrator Euler (semi-implicit): no damping or velocity-dependent forces in
    the model, so the implicit integrators buy nothing, and RK4 would smear the
    one-step push-off impulse over its stages.
    cone elliptic: pyramidal cones doubled the rolling foot's slip.
    Newton solver with a tight tolerance, so reruns and finite-difference
    Jacobians of the step map are not limited by solver noise.
  -->
  <option timestep="1e-4" integrator="Euler" cone="elliptic" solver="Newton"
          iterations="100" tolerance="1e-12" ls_iterations="50" gravity="0 0 -9.81"/>

  <default>
    <default class="walker">
      <!-- frictionless hinges, no armature: the walker is passive -->
      <joint type="hinge" axis="0 -1 0" damping="0" armature="0" frictionloss="0"/>
      <!-- body geoms are visual only: no collisions, no mass (inertials are explicit) -->
      <geom contype="0" conaffinity="0" group="1" mass="0" rgba="0.7 0.7 0.75 1"/>
      <site group="4" size="0.01" rgba="1 0.2 0.2 1"/>
      <!--
        Locks (knees, ankles): time constant 2*dt = 2e-4 s (the stiffest allowed;
        the default 0.02 s lets the locked knee bend by 0.1 rad under body weight),
        critically damped; impedance dmin = dmax = 0.9999 (the highest allowed).
        What a soft lock lets through during the one-step push-off force is
        (1 - d)/d times its regulariser scale dof_invweight0; build_model divides
        that by LOCK_INVWEIGHT_DIVISOR (1000) for the knee and ankle dofs, which
        takes the push-off's leak from 2.3 % to 2e-7 of the impulse response (these
        joints have no limits or friction loss, so nothing else uses invweight0).
      -->
      <equality solref="0.0002 1" solimp="0.9999 0.9999 0.001 0.5 2"/>
      <default class="foot">
        <!--
          Foot contacts. contype is switched between 1 (on) and 0 (off) by the
          controller; the floor has conaffinity 1, the feet conaffinity 0, so
          the two feet never touch each other.
          condim 3 with friction 10: the feet must not slip, as in the analytic
          model (rolling, and a no-slip plastic heel strike). While rolling,
          friction 0.5-2 made no difference. The heel strike's tangential impulse
          is 0.26 of the normal one at the nominal gait but 2.09 at push-off
          15.4 N s (analytic, crouch 0), and the ratio grows without bound toward
          the push-off at which the normal impulse vanishes: with friction 2 the
          heel slid there, the step map had a stick-slip kink 5e-7 from the fixed
          point and the MuJoCo gait came out unstable (|multiplier| 3.08, analytic
          0.85). Inside the cone the friction coefficient changes nothing (the
          elliptic cone's tangential regulariser does not depend on it): the
          nominal and crouched gaits are bit-identical with 2, 4 and 10.
          solref in the direct form (-stiffness, -damping) = (-0.01/dt^2, -1/dt),
          set from the timestep by build_model: damping 1/dt arrests the normal and
          tangential contact velocity within one step (heel strike is a plastic
          impact, velocities within 7e-4 of the exact one after one step, the rest
          is that step's gravity); the small stiffness keeps the position
          correction of the impact's penetration from throwing the heel back up.
          solimp (0.5, 0.9999, width 2 um), for rolling: the velocity-level contact
          drifts the rolling sole up by ~7 nm per step (the centripetal term of
          the linearised step); with d = 0.9999 at zero penetration nothing holds
          it down and the contact dropped out for one step in every 6 to 14 (the
          step map then had jumps of 1e-4). dmin = 0.5 lets half a step of gravity
          through at zero penetration (50 nm per step), so the sole settles about
          1 um deep, where d is near dmax, and never drops out (0 drops in 8000
          steps). During the heel-strike collision the controller switches the
          leading foot to (0.9999, 0.9999) (controller.IMPACT_SOLIMP), because
          dmin 0.5 spreads the impact over several steps (section state off the
          analytic one by 4e-3 instead of 4e-4).
          margin 1e-6 m: a contact is in the solver once the sole is within 1 um of
          the floor; the controller places the stance sole and the touching-down
          heel at half the margin, so the contact engages in the very step that
          starts at touch-down and acts on the velocity only (without a margin the
          foot penetrates by dt * v first, and the position correction threw it
          back up at 0.11 m/s). The feet thus rest ~0.3 um above the floor.
          priority 1: the foot's solref/solimp/friction are used as they are (the
          floor's defaults would otherwise be mixed in and soften the contact).
        -->
        <geom contype="1" conaffinity="0" condim="3" priority="1" margin="1e-6"
              friction="10 0.005 0.0001" solref="-1e6 -1e4" solimp="0.5 0.9999 2e-6 0.5 2"
              rgba="0.3 0.3 0.35 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- the upper body: a point mass at the hip; it translates only -->
    <body name="pelvis" pos="0 0 0" childclass="walker">
      <joint name="rootx" type="slide" axis="1 0 0"/>
      <joint name="rootz" type="slide" axis="0 0 1"/>
      <!-- mass from WalkerParams; the rotational inertia is irrelevant (no rotation
           dof) and is set to a tiny positive value only because MuJoCo needs one -->
      <inertial pos="0 0 0" mass="1" diaginertia="1e-6 1e-6 1e-6"/>
      <geom name="pelvis_geom" type="sphere" size="0.06" rgba="0.8 0.5 0.3 1"/>
      <site name="hip" pos="0 0 0"/>

      <body name="right_thigh" pos="0 0 0">
        <joint name="right_hip"/>
        <inertial pos="0 0 -0.2" mass="1" diaginertia="0.1 0.1 0.1"/>
        <geom name="right_thigh_geom" type="capsule" size="0.04" fromto="0 0 0 0 0 -0.4"/>
        <body name="right_shank" pos="0 0 -0.4">
          <joint name="right_knee"/>
          <inertial pos="0 0 -0.2" mass="1" diaginertia="0.1 0.1 0.1"/>
          <geom name="right_shank_geom" type="capsule" size="0.03" fromto="0 0 0 0 0 -0.4"/>
          <site name="right_knee_site" pos="0 0 0"/>
          <body name="right_foot" pos="0 0 -0.4">
            <joint name="right_ankle"/>
            <inertial pos="0.05 0 -0.015" mass="1" diaginertia="0.01 0.01 0.01"/>
            <site name="right_ankle_site" pos="0 0 0"/>
            <!-- the arc: a capsule across the plane (axis along y), radius R, centred
                 at the arc centre; half-width 0.04 m is visual (contacts are planar) -->
            <geom name="right_arc" class="foot" type="capsule" size="0.3 0.04"
                  pos="0.05 0 0.25" zaxis="0 1 0"/>
            <!-- the toe: a 1 mm sphere inside the arc, tangent to it at the toe
                 point; once the capsule contact is switched off at the toe event,
                 the foot pivots on it (the pivot drifts by 1 mm x the pivot angle) -->
            <geom name="right_toe" class="foot" type="sphere" size="0.001" pos="0.16 0 -0.03"/>
            <site name="right_arc_centre" pos="0.05 0 0.25"/>
            <site name="right_toe_site" pos="0.16 0 -0.03"/>
            <site name="right_heel_site" pos="-0.1 0 -0.03"/>
          </body>
        </body>
      </body>

      <body name="left_thigh" pos="0 0 0">
        <joint name="left_hip"/>
        <inertial pos="0 0 -0.2" mass="1" diaginertia="0.1 0.1 0.1"/>
        <geom name="left_thigh_geom" type="capsule" size="0.04" fromto="0 0 0 0 0 -0.4"
              rgba="0.55 0.55 0.65 1"/>
        <body name="left_shank" pos="0 0 -0.4">
          <joint name="left_knee"/>
          <inertial pos="0 0 -0.2" mass="1" diaginertia="0.1 0.1 0.1"/>
          <geom name="left_shank_geom" type="capsule" size="0.03" fromto="0 0 0 0 0 -0.4"
                rgba="0.55 0.55 0.65 1"/>
          <site name="left_knee_site" pos="0 0 0"/>
          <body name="left_foot" pos="0 0 -0.4">
            <joint name="left_ankle"/>
            <inertial pos="0.05 0 -0.015" mass="1" diaginertia="0.01 0.01 0.01"/>
            <site name="left_ankle_site" pos="0 0 0"/>
            <geom name="left_arc" class="foot" type="capsule" size="0.3 0.04"
                  pos="0.05 0 0.25" zaxis="0 1 0" rgba="0.25 0.25 0.4 1"/>
            <geom name="left_toe" class="foot" type="sphere" size="0.001" pos="0.16 0 -0.03"/>
            <site name="left_arc_centre" pos="0.05 0 0.25"/>
            <site name="left_toe_site" pos="0.16 0 -0.03"/>
            <site name="left_heel_site" pos="-0.1 0 -0.03"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <tendon>
    <!-- hip spring: length = right_hip - left_hip (the inter-leg angle), rest
         length 0, stiffness = WalkerParams.hip_k_Nm_per_rad; this gives the
         torques (-k*d, +k*d) on (right_hip, left_hip) -->
    <fixed class="walker" name="hip_spring" stiffness="0" springlength="0 0">
      <joint joint="right_hip" coef="1"/>
      <joint joint="left_hip" coef="-1"/>
    </fixed>
  </tendon>

  <equality>
    <!-- class="walker" gives the stiff lock solref/solimp (a childclass does not
         reach elements outside the worldbody).
         joint locks: joint = qpos0 + polycoef[0] (qpos0 = 0). Ankles always at 0;
         knees at -crouch (knee qpos = -flexion), switched by the controller via
         data.eq_active. The knees start unlocked. -->
    <joint class="walker" name="right_knee_lock" joint1="right_knee" polycoef="0 0 0 0 0" active="false"/>
    <joint class="walker" name="left_knee_lock" joint1="left_knee" polycoef="0 0 0 0 0" active="false"/>
    <joint class="walker" name="right_ankle_lock" joint1="right_ankle" polycoef="0 0 0 0 0" active="true"/>
    <joint class="walker" name="left_ankle_lock" joint1="left_ankle" polycoef="0 0 0 0 0" active="true"/>
  </equality>
</mujoco>
