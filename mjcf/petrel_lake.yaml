# Calibrated by petrel-mj calibrate on 2026-12-15 18:09 UTC from petrel.yaml: coefficients.X0,
# main_mass.l_yh fitted to the lake profile of Fig. 7 by scripts/calibrate_lake.py (targets
# vertical_speed = -0.18 +- 0.01 m/s, pitch = -33 +- 1 deg).
# The PETREL vehicle calibrated to the lake profile of Fig. 7 (docs/calibration.md).
# Written by scripts/calibrate_lake.py; do not edit by hand. Two entries differ from
# petrel.yaml: coefficients.X0 and main_mass.l_yh (their sources give the fit and its
# 95 % interval). The Fig. 9 turning circle is predicted, not fitted.
# PETREL hybrid-driven underwater glider: every physical parameter, once, with its unit and source.
# Sources: "Table I/II/III" = the PETREL paper ("Motion Characteristic Analysis of a Hybrid-Driven
# Underwater Glider"); "docs/model.md#..." = this project's reading of the paper where it is
# incomplete or inconsistent (docs/model.md);
# "choice" = a project choice, explained in mjcf/README.md.
# Frames: paper body frame, x forward, y up, z starboard, origin at the centre of buoyancy.
# Each entry is {value, unit, source}; units are checked on load.
name: petrel_lake

environment:
  rho: {value: 1000.0, unit: kg/m^3, source: "choice: fresh water (the lake trials); the paper gives no density"}
  g: {value: 9.81, unit: m/s^2, source: "choice: standard gravity"}

geometry:
  L: {value: 3.19, unit: m, source: "Table II: reference length"}
  S: {value: 0.06, unit: m^2, source: "Table II: reference area"}
  D: {value: 0.18, unit: m, source: "Table II: propeller diameter"}
  l_b: {value: 1.30, unit: m, source: "Table II: bladder position along body x"}

roll_mass:
  m: {value: 1.38, unit: kg, source: "Table II: m_r"}
  l_rx: {value: 0.63, unit: m, source: "Table II: L_rx"}
  l_rr: {value: 0.045, unit: m, source: "Table II: l_rr, pendulum arm"}
  J: {value: [0.0026, 0.0013, 0.0015], unit: kg*m^2, source: "Table II: J_xGr, J_yGr, J_zGr about its own centre"}

pitch_mass:
  m: {value: 9.0, unit: kg, source: "Table II: m_p"}
  l_p: {value: 0.5, unit: m, source: "Table II: l_p, neutral position along body x"}
  J: {value: [0.0368, 0.0496, 0.0497], unit: kg*m^2, source: "Table II: J_xGp, J_yGp, J_zGp about its own centre"}

main_mass:
  m: {value: 119.18, unit: kg, source: "Table II: m_h (hull, wings, fins and propeller)"}
  l_xh: {value: -0.04505286121832522, unit: m, source: "docs/model.md#main-mass-trim: not in the paper; -(m_r l_rx + m_p l_p) / m_h = -0.04505 trims x_G = 0 at dlp = 0"}
  l_yh: {value: -0.027619156647814717, unit: m, source: "fitted by petrel-mj calibrate on 2026-12-15 18:09 UTC to the lake profile of Fig. 7 by scripts/calibrate_lake.py (targets vertical_speed = -0.18 +- 0.01 m/s, pitch = -33 +- 1 deg): 95 % interval [-0.02965, -0.02559]; was -0.02 (Table II: l_hy)"}
  J: {value: [1.1739, 87.324, 86.655], unit: kg*m^2, source: "Table II: J_xGh, J_yGh, J_zGh about its own centre"}

added_mass:
  l11: {value: 12.0, unit: kg, source: "Table III: lambda_11"}
  l22: {value: 170.49, unit: kg, source: "Table III: lambda_22"}
  l33: {value: 125.79, unit: kg, source: "Table III: lambda_33"}
  l44: {value: 6.0, unit: kg*m^2, source: "Table III: lambda_44"}
  l55: {value: 46.0, unit: kg*m^2, source: "Table III: lambda_55"}
  l66: {value: 52.0, unit: kg*m^2, source: "Table III: lambda_66"}
  l26: {value: -46.0, unit: kg*m, source: "Table III: lambda_26, M_A[v, r]"}
  l35: {value: 31.0, unit: kg*m, source: "Table III: lambda_35, M_A[w, q]"}

coefficients:
  X0: {value: -1.3845426300795871, unit: "-", source: "fitted by petrel-mj calibrate on 2026-12-15 18:09 UTC to the lake profile of Fig. 7 by scripts/calibrate_lake.py (targets vertical_speed = -0.18 +- 0.01 m/s, pitch = -33 +- 1 deg): 95 % interval [-1.949, -0.8199]; was -0.34 (Table III: X_0, drag)"}
  Xn: {value: 0.21, unit: "-", source: "Table III: X_n, thrust"}
  Kp: {value: -0.2, unit: "-", source: "Table III: K_p"}
  Kn: {value: 0.033, unit: "-", source: "Table III: K_n, propeller torque"}
  Ya: {value: 10.0, unit: "-", source: "Table III: Y_a, lift (the paper's Fig. 4 uses 11 with wings, 4 without)"}
  Yr: {value: 2.0, unit: "-", source: "Table III: Y_r"}
  Ydh: {value: -0.68, unit: "-", source: "Table III: Y_dh"}
  Zb: {value: 3.0, unit: "-", source: "Table III: Z_beta"}
  Zq: {value: -0.58, unit: "-", source: "Table III: Z_q"}
  Zdv: {value: 0.68, unit: "-", source: "docs/model.md#coefficients: Table III's 'Z_alpha-dot' is Z'dv"}
  Mb: {value: 0.4, unit: "-", source: "Table III: M_beta"}
  Mq: {value: -0.145, unit: "-", source: "Table III: M_q"}
  Mdv: {value: 0.21, unit: "-", source: "docs/model.md#coefficients: Table III's 'M_alpha-dot' is M'dv"}
  Na: {value: -0.61, unit: "-", source: "Table III: N_a"}
  Nr: {value: -0.157, unit: "-", source: "Table III: N_r"}
  Ndh: {value: 0.21, unit: "-", source: "Table III: N_dh"}
  Zp: {value: 0.0, unit: "-", source: "docs/model.md#coefficients: in eq. (8), absent from Table III: zero"}
  Kb: {value: 0.0, unit: "-", source: "docs/model.md#coefficients: in eq. (8), absent from Table III: zero"}
  Kq: {value: 0.0, unit: "-", source: "docs/model.md#coefficients: in eq. (8), absent from Table III: zero"}
  Kdv: {value: 0.0, unit: "-", source: "docs/model.md#coefficients: in eq. (8), absent from Table III: zero"}
  Mp: {value: 0.0, unit: "-", source: "docs/model.md#coefficients: in eq. (8), absent from Table III: zero"}

controls:
  dB: {value: [-7.0, 7.0], unit: N, source: "Table I: bladder net buoyancy, positive up"}
  dlp: {value: [-0.2, 0.2], unit: m, source: "Table I: pitch-mass shift; positive toward the nose (docs/model.md#pitch-mass-sign)"}
  delta_r: {value: [-1.5707963267948966, 1.5707963267948966], unit: rad, source: "Table I: roll pendulum angle"}
  n: {value: [-17.0, 17.0], unit: rev/s, source: "Table I: propeller speed"}
  delta_h: {value: [-0.7853981633974483, 0.7853981633974483], unit: rad, source: "Table I: horizontal fins"}
  delta_v: {value: [-0.7853981633974483, 0.7853981633974483], unit: rad, source: "Table I: vertical fins"}

# Servos that hold the internal masses and fins at their commanded pose. The paper treats these
# as quasi-static; stiff servos reproduce that to about m g / kp (docs/model.md#internal-masses). Joint armature
# sets each servo's natural frequency to `bandwidth`, which keeps large time steps stable.
replay:
  # +1: gravity's yaw moment from the roll mass's sideways offset is -W z_G sin(theta), as
  # physics has it. -1: the opposite sign, which reproduces every printed number of the
  # paper's Fig. 5 (a probable erratum of the paper, docs/model.md#fig-5). Rudder-steered
  # runs (z_G = 0) are the same either way.
  yaw_gravity_sign: {value: 1, unit: "-", source: "physical sign (docs/model.md#fig-5); -1 replays the paper's Fig. 5"}

servos:
  pitch_kp: {value: 1.0e+7, unit: N/m, source: "choice: docs/model.md#internal-masses, servo yield 3e-5"}
  roll_kp: {value: 1.0e+4, unit: N*m/rad, source: "choice: docs/model.md#internal-masses"}
  fin_kp: {value: 10.0, unit: N*m/rad, source: "choice: fins carry no hydrodynamic load in this model"}
  bandwidth: {value: 30.0, unit: rad/s, source: "choice: docs/model.md#internal-masses, 20 to 40 rad/s keeps dt = 0.05 s stable"}
  propeller_kv: {value: 0.05, unit: N*m*s/rad, source: "choice: spins the propeller joint only"}
  appendage_mass: {value: 0.05, unit: kg, source: "choice: mass of each fin and of the propeller, taken out of m_h"}
  appendage_size: {value: 0.1, unit: m, source: "choice: each appendage has the inertia of a cube of this edge, m a^2 / 6: negligible next to the hull, but not zero"}
  joint_pad: {value: 0.05, unit: "-", source: "choice: each servo joint travels this fraction of its Table I range beyond either end, so the joint limits never engage"}

# The pressure hull as the free surface and seawater see it (docs/environment.md). The paper
# gives no hull diameter: the radius is that of a circle of the reference area S. Zero
# compressibility and thermal expansion keep the displaced volume, and so the paper's replays,
# as they are.
hull:
  radius: {value: 0.138, unit: m, source: "choice: a circle of Table II's reference area S = 0.06 m^2"}
  length: {value: 3.19, unit: m, source: "choice: Table II's reference length L; the free surface cuts the hull at stations along it"}
  compressibility: {value: 0.0, unit: 1/Pa, source: "choice: 0 keeps the paper's replays; an aluminium glider hull is about 3e-10 1/Pa, Seaglider's is matched to seawater, about 4.4e-10 1/Pa (Eriksen et al. 2001)"}
  thermal_expansion: {value: 0.0, unit: 1/K, source: "choice: 0 keeps the paper's replays; aluminium 6061 is 7e-5 1/K (volumetric, 3 x 2.3e-5)"}
  reference_temperature: {value: 20.0, unit: degC, source: "choice: the temperature at which the displaced volume is the nominal one"}

# Actuator rate limits, efficiencies and the hotel load (docs/environment.md#energy). They act
# only when a run asks for actuator dynamics or energy; the paper's replays keep instant
# actuators.
power:
  pump_rate: {value: 10.0, unit: cc/s, source: "choice: a glider buoyancy pump moves about 5 to 20 cc/s (the lake trial's 500 cc in under a minute)"}
  pump_efficiency: {value: 0.5, unit: "-", source: "choice: hydraulic pump and motor together"}
  pitch_speed: {value: 0.01, unit: m/s, source: "choice: a lead-screw battery shift, the +-0.2 m travel in 40 s"}
  roll_speed: {value: 0.2, unit: rad/s, source: "choice: a geared roll motor, the +-90 degree travel in about 16 s"}
  motor_efficiency: {value: 0.5, unit: "-", source: "choice: small geared DC motors"}
  propeller_efficiency: {value: 0.5, unit: "-", source: "choice: motor and shaft seal, shaft power over electrical power"}
  hotel: {value: 1.0, unit: W, source: "choice: computer, sensors and radio of a glider, about 0.5 to 2 W"}

# Navigation sensors of the tasks' sensors="realistic" option (docs/environment.md#sensors):
# white noise (standard deviation), a constant bias drawn once per episode with this standard
# deviation (the heading and DVL biases) or fixed (the depth bias), and the update rate.
sensors:
  depth_noise: {value: 0.05, unit: m, source: "choice: a 0.1 % full-scale pressure sensor of 50 m"}
  depth_bias: {value: 0.0, unit: m, source: "choice: a calibrated sensor"}
  depth_rate: {value: 1.0, unit: Hz, source: "choice: the lake trials' 1 s sampling (Fig. 7)"}
  attitude_noise: {value: 0.005, unit: rad, source: "choice: about 0.3 degrees, a MEMS attitude and heading reference"}
  heading_bias: {value: 0.02, unit: rad, source: "choice: about 1 degree of magnetic compass error"}
  ahrs_rate: {value: 10.0, unit: Hz, source: "choice: a MEMS attitude and heading reference"}
  dvl_noise: {value: 0.01, unit: m/s, source: "choice: a small 600 kHz Doppler velocity log"}
  dvl_bias: {value: 0.002, unit: m/s, source: "choice: a small 600 kHz Doppler velocity log"}
  dvl_range: {value: 30.0, unit: m, source: "choice: bottom-lock altitude of a small 600 kHz Doppler velocity log"}
  dvl_rate: {value: 1.0, unit: Hz, source: "choice: a small 600 kHz Doppler velocity log"}
  gps_noise: {value: 3.0, unit: m, source: "choice: a consumer GPS fix"}
  gps_rate: {value: 1.0, unit: Hz, source: "choice: a consumer GPS fix, taken only while the antenna is above the surface"}
