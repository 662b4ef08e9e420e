# Rudder against roll-mass steering (section IV.D, Figs. 5 and 6).
name: steering
description: >
  Section IV.D: "the maximum swerving capability of PETREL is more remarkable by
  deflecting the vertical rudder for steering than by rotating the roll mass." Glide
  helices with the paper's dB = 7 N, dlp = +0.1 m (docs/model.md#pitch-mass-sign), steered either by the
  rudder (delta_v) or by the roll mass (delta_r), at a control effort from 10 % to 100 %
  of the Table I range (0.785 rad rudder, 1.571 rad roll), for a roll-mass pendulum arm
  l_rr from Table II's 0.045 m up to 1.5 m. Scenarios rudder_paper and roll_paper hold
  the paper's own settings (0.7 rad, Fig. 6; 1.57 rad, Fig. 5). All figures are steady
  states (trims) of the full model.
seed: 0

design:
  roll_mass.l_rr: {values: [0.045, 0.06, 0.08, 0.1, 0.15, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0, 1.2, 1.5]}
  effort:                       # fraction of the Table I range
    set: {scenarios.rudder.controls.delta_v: 0.7853981633974483,
          scenarios.roll.controls.delta_r: 1.5707963267948966}
    range: [0.1, 1.0]
    levels: 10

scenarios:
  rudder: {trim: {controls: {dB: 7.0, dlp: 0.1, delta_v: 0.7}}}
  roll: {trim: {controls: {dB: 7.0, dlp: 0.1, delta_r: 1.57}}}
  rudder_paper: {trim: {controls: {dB: 7.0, dlp: 0.1, delta_v: 0.7}}}
  roll_paper: {trim: {controls: {dB: 7.0, dlp: 0.1, delta_r: 1.57}}}

metrics:
  rudder_diameter: rudder.turning_diameter
  roll_diameter: roll.turning_diameter
  rudder_effort: rudder.steering_effort
  roll_effort: roll.steering_effort
  rudder_energy: rudder.energy_per_km
  roll_energy: roll.energy_per_km
  rudder_speed: rudder.glide_speed
  roll_speed: roll.glide_speed
  roll_bank: roll.roll
  paper_rudder_diameter: rudder_paper.turning_diameter
  paper_roll_diameter: roll_paper.turning_diameter
  paper_roll_bank: roll_paper.roll

sampler: {kind: grid}

# energy_per_km (hydro.power.electrical_power): hotel_W and the efficiencies override the
# vehicle's power section (mjcf/petrel.yaml: power.hotel, ...); depth_m and
# pitch_energy_J_per_m are the study's own.
power:
  hotel_W: 1.0                  # W
  propeller_efficiency: 0.3     # - (unused: no thrust)
  pump_efficiency: 0.4          # -
  depth_m: 50.0                 # m

report:
  plots:
    - {kind: line, x: roll_mass.l_rr, y: [paper_roll_diameter, paper_rudder_diameter], logx: true, logy: true,
       file: diameter_vs_roll_arm.png, title: "turning diameter at the paper's settings against the roll-mass arm"}
    - {kind: sensitivity}
  analysis: steering
