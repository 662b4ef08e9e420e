# The paper's claim that a bladder in the nose saves pitch-mass travel (section IV.A, eq. 12).
name: bladder_position
description: >
  Section IV.A: "It is energy efficient to place the buoyancy bladder in the nose section
  of vehicle, in that the buoyancy change does contribution to pitch moment and then
  shortens the displacement of pitch mass." The bladder position l_b runs from mid-body
  (l_b = 0, at the centre of buoyancy) to the nose (l_b = 1.3 m, Table II). For each
  diving glide angle from 10 to 40 deg, the pitch-mass shift that holds the glide with
  the lake trial's 500 cc bladder (dB = -4.905 N) is found from eq. (12) as printed
  (scenario eq12) and from the full model's steady glide at that pitch (scenario model).
  Energy per km is the saw-tooth power model below, with an assumed 100 J per metre of
  pitch-mass travel.
seed: 0

design:
  geometry.l_b: {range: [0.0, 1.3], levels: 14}
  glide_angle:                  # deg, negative diving: the glide pitch angle of eq. (12)
    set: [scenarios.eq12.pitch_deg, scenarios.model.pitch_deg]
    values: [-10.0, -15.0, -20.0, -25.0, -30.0, -35.0, -40.0]

scenarios:
  eq12: {eq12: {pitch_deg: -30.0, dB: -4.905}}
  model: {glide: {pitch_deg: -30.0, dB: -4.905}}

metrics:
  travel_eq12: eq12.pitch_mass_travel
  shift_eq12: eq12.pitch_mass_shift
  travel_model: model.pitch_mass_travel
  shift_model: model.pitch_mass_shift
  feasible_model: model.feasible
  speed_model: model.glide_speed
  path_angle_model: model.path_angle
  energy_model: model.energy_per_km

sampler: {kind: grid}

# energy_per_km (hydro.power.electrical_power): hotel_W and the efficiencies override the
# vehicle's power section (mjcf/petrel.yaml: power.hotel, ...); depth_m and
# pitch_energy_J_per_m are the study's own.
power:
  hotel_W: 1.0                  # W, electronics
  propeller_efficiency: 0.3     # - (unused: no thrust)
  pump_efficiency: 0.4          # -, oil pump against rho g depth
  depth_m: 50.0                 # m, saw-tooth depth
  pitch_energy_J_per_m: 100.0   # J/m, assumed: a 5 W drive moving the 9 kg mass at 5 cm/s

report:
  plots:
    - {kind: line, x: geometry.l_b, y: travel_model, group: glide_angle, file: travel_vs_bladder_position.png,
       title: "pitch-mass travel for a 500 cc glide at pitch angle (full model = eq. 12)"}
    - {kind: line, x: geometry.l_b, y: energy_model, group: glide_angle, file: energy_vs_bladder_position.png,
       title: "energy per km, 500 cc saw-tooth to 50 m"}
    - {kind: sensitivity}
  analysis: bladder_position
