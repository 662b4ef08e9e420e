# A 200-design Latin hypercube over lift, drag, bladder position and rudder effectiveness,
# with steady-state (trim) metrics only: the study the benchmark times (scripts/bench_study.py).
name: design_space
description: >
  Design-space exploration of PETREL around the paper's vehicle: 200 designs (Latin
  hypercube) over the lift slope Y'a (4 = no wings to 11 = wings), the drag X'0, the
  bladder position l_b and the rudder effectiveness Z'dv. Each design is a 30 deg dive
  with the lake trial's 500 cc bladder (full model, solved for the pitch-mass shift) and
  a diving helix on the rudder (500 cc, pitch mass neutral, delta_v = 0.7 rad; trim of
  the full model). Energy per km is the saw-tooth power model below.
seed: 0

design:
  coefficients.Ya: {range: [4.0, 11.0]}
  coefficients.X0: {range: [-0.5, -0.2]}
  geometry.l_b: {range: [0.0, 1.3]}
  coefficients.Zdv: {range: [0.3, 1.0]}

scenarios:
  dive: {glide: {pitch_deg: -30.0, dB: -4.905}}        # 500 cc = 4.905 N
  helix: {trim: {controls: {dB: -4.905, dlp: 0.0, delta_v: 0.7}}}  # a rudder helix while diving

metrics:
  glide_speed: dive.glide_speed
  glide_ratio: dive.glide_ratio
  pitch_mass_travel: dive.pitch_mass_travel
  energy_per_km: dive.energy_per_km
  turning_diameter: helix.turning_diameter
  helix_speed: helix.glide_speed

sampler: {kind: lhs, samples: 200, seed: 1}
objectives: {energy_per_km: minimize, turning_diameter: minimize}

# energy_per_km (hydro.power.electrical_power): hotel_W and the efficiencies override the
# vehicle's power section (mjcf/petrel.yaml: power.hotel, ...); depth_m and
# pitch_energy_J_per_m are the study's own.
power:
  hotel_W: 1.0                 # W
  propeller_efficiency: 0.3    # -
  pump_efficiency: 0.4         # -
  depth_m: 50.0                # m
  pitch_energy_J_per_m: 20.0   # J per metre of pitch-mass travel

report:
  plots:
    - {kind: pareto, x: energy_per_km, y: turning_diameter, color: coefficients.Ya,
       title: "design_space: energy per km against turning diameter"}
    - {kind: scatter, x: coefficients.Ya, y: glide_ratio, color: coefficients.X0}
    - {kind: sensitivity}
