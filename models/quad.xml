<!--
  mjdmc quadcopter: a "+" frame, 2.000 kg, arm length 0.3 m.  The robot only:
  no floor, lights or free joint (the scene builder attaches it under a free
  joint).  Body frame: x forward (rotor1), y left (rotor4), z up.

  Rotor layout from thesis (3.11) with z up:
    tau_phi   = l (f4 - f2)   ->  rotor2 on -y, rotor4 on +y
    tau_theta = l (f3 - f1)   ->  rotor1 on +x, rotor3 on -x
  Spin: rotors 1 and 3 turn counter-clockwise seen from above, so their
  reaction torque on the body is -c f about body z; rotors 2 and 4 turn
  clockwise (+c f).  Drag-to-lift ratio c = b/k = 0.016 m (gear[5]).
    tau_psi = c (-f1 + f2 - f3 + f4)

  Mass split (kg), inertia computed by MuJoCo from these geoms:
    core box 1.000, two arms 0.100 each, four motors 0.150 each,
    four rotor discs 0.020 each, four landing legs 0.030 each   = 2.000
  The parts are placed so that the centre of mass is the body origin.

  Motors: ctrlrange 0 .. 15 N per rotor (f_max).  Hover needs 4.905 N each;
  the thesis' full thrust margin T = mg + 20 N = 39.62 N (9.9 N each) leaves
  5.1 N per rotor for torques.  See docs/plant.md.
-->
<mujoco model="quad">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.002" gravity="0 0 -9.81"/>

  <default>
    <default class="quad">
      <default class="collision">
        <geom contype="1" conaffinity="1" group="3" rgba="0.6 0.6 0.6 0.4"
              friction="0.8 0.005 0.0001"/>
      </default>
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0" density="0"/>
      </default>
      <default class="rotor">
        <motor ctrlrange="0 15"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="body" childclass="quad">
      <!-- collision geoms carry the mass -->
      <geom name="core" class="collision" type="box" pos="0 0 0.006" size="0.08 0.08 0.03" mass="1.0"/>
      <geom name="arm_x" class="collision" type="capsule" fromto="-0.3 0 0 0.3 0 0"
            size="0.012" mass="0.1"/>
      <geom name="arm_y" class="collision" type="capsule" fromto="0 -0.3 0 0 0.3 0"
            size="0.012" mass="0.1"/>
      <geom name="motor1" class="collision" type="cylinder" pos="0.3 0 0" size="0.02 0.02" mass="0.15"/>
      <geom name="motor2" class="collision" type="cylinder" pos="0 -0.3 0" size="0.02 0.02" mass="0.15"/>
      <geom name="motor3" class="collision" type="cylinder" pos="-0.3 0 0" size="0.02 0.02" mass="0.15"/>
      <geom name="motor4" class="collision" type="cylinder" pos="0 0.3 0" size="0.02 0.02" mass="0.15"/>
      <!-- first moments about z: discs 4*0.02*0.03 + legs 4*0.03*(-0.07) + core 1.0*0.006 = 0 -->
      <geom name="disc1" class="collision" type="cylinder" pos="0.3 0 0.03" size="0.12 0.004" mass="0.02"/>
      <geom name="disc2" class="collision" type="cylinder" pos="0 -0.3 0.03" size="0.12 0.004" mass="0.02"/>
      <geom name="disc3" class="collision" type="cylinder" pos="-0.3 0 0.03" size="0.12 0.004" mass="0.02"/>
      <geom name="disc4" class="collision" type="cylinder" pos="0 0.3 0.03" size="0.12 0.004" mass="0.02"/>
      <!-- landing legs: vertical capsules under the arms, feet at z = -0.14 -->
      <geom name="leg1" class="collision" type="capsule" fromto="0.15 0 -0.01 0.15 0 -0.13" size="0.01" mass="0.03"/>
      <geom name="leg2" class="collision" type="capsule" fromto="0 -0.15 -0.01 0 -0.15 -0.13" size="0.01" mass="0.03"/>
      <geom name="leg3" class="collision" type="capsule" fromto="-0.15 0 -0.01 -0.15 0 -0.13" size="0.01" mass="0.03"/>
      <geom name="leg4" class="collision" type="capsule" fromto="0 0.15 -0.01 0 0.15 -0.13" size="0.01" mass="0.03"/>

      <!-- visual only -->
      <geom name="canopy" class="visual" type="ellipsoid" pos="0 0 0.03" size="0.07 0.07 0.025" rgba="0.15 0.35 0.8 1"/>
      <geom name="nose" class="visual" type="sphere" pos="0.09 0 0" size="0.015" rgba="0.9 0.2 0.2 1"/>

      <site name="imu" pos="0 0 0" size="0.01"/>
      <site name="rotor1" pos="0.3 0 0.03" size="0.01"/>
      <site name="rotor2" pos="0 -0.3 0.03" size="0.01"/>
      <site name="rotor3" pos="-0.3 0 0.03" size="0.01"/>
      <site name="rotor4" pos="0 0.3 0.03" size="0.01"/>
    </body>
  </worldbody>

  <actuator>
    <motor name="rotor1" class="rotor" site="rotor1" gear="0 0 1 0 0 -0.016"/>
    <motor name="rotor2" class="rotor" site="rotor2" gear="0 0 1 0 0 0.016"/>
    <motor name="rotor3" class="rotor" site="rotor3" gear="0 0 1 0 0 -0.016"/>
    <motor name="rotor4" class="rotor" site="rotor4" gear="0 0 1 0 0 0.016"/>
  </actuator>

  <!-- What the agent measures (mjdmc/sim/sensing.py adds the noise; MuJoCo's own `noise`
       attribute is not applied by MuJoCo): body rates and specific force in the IMU frame, and
       a position fix, velocity and attitude in the world frame (GNSS / motion capture, AHRS). -->
  <sensor>
    <gyro name="gyro" site="imu"/>
    <accelerometer name="accelerometer" site="imu"/>
    <framepos name="position" objtype="site" objname="imu"/>
    <framelinvel name="velocity" objtype="site" objname="imu"/>
    <framequat name="attitude" objtype="site" objname="imu"/>
  </sensor>
</mujoco>
