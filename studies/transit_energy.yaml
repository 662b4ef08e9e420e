# Range per unit of energy against the current speed: glide, thrust and hybrid transits.
name: transit_energy
description: >
  How far does PETREL get per kJ of battery through a current, gliding, under the
  propeller, or switching between them? Task transit (tasks/transit.py) with its baseline
  controller (TransitBaseline): launched at the surface, one waypoint 400 m ahead along +x
  (accept radius 25 m), saw-tooth glides to 30 m with GPS fixes at the surface, thrust
  legs at 10 m and 6.8 rev/s, an energy meter integrating the electrical power (pump,
  servos, fins, propeller, the vehicle file's 1 W hotel load) at every step. The current
  is uniform and steady, 0 to 0.5 m/s, either a head current against the route
  (xi, eta, zeta) = (-U, 0, 0) or a cross current (0, 0, U) (plan view -y, across the
  leg); scenario still is U = 0 for both. Mode glide never runs the propeller, thrust
  always does, hybrid glides but runs the propeller while the glide's predicted speed over
  ground along the line is below 0.15 m/s (until it is back above 0.2 m/s). Every episode
  has the same seed (the same launch) and runs to the arrival or the task's time limit of
  2000 s (route length / 0.3 m/s x 1.5). range_per_energy is route progress (m, negative
  if pushed back) over the energy used (kJ). Runs in 1 to 2 min with --workers 2.
seed: 0

design:
  mode:                         # the baseline's mode in every scenario
    set: [scenarios.still.options.mode,
          scenarios.head_005.options.mode, scenarios.head_010.options.mode, scenarios.head_015.options.mode,
          scenarios.head_020.options.mode, scenarios.head_025.options.mode, scenarios.head_030.options.mode,
          scenarios.head_035.options.mode, scenarios.head_040.options.mode, scenarios.head_050.options.mode,
          scenarios.cross_005.options.mode, scenarios.cross_010.options.mode, scenarios.cross_015.options.mode,
          scenarios.cross_020.options.mode, scenarios.cross_025.options.mode, scenarios.cross_030.options.mode,
          scenarios.cross_035.options.mode, scenarios.cross_040.options.mode, scenarios.cross_050.options.mode]
    values: [glide, thrust, hybrid]

# (xi, eta, zeta) m/s; waypoints plan-view (x, y) m; mode is set by the design variable
scenarios:
  still:     {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [0.0, 0.0, 0.0]}}
  head_005:  {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [-0.05, 0.0, 0.0]}}
  head_010:  {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [-0.10, 0.0, 0.0]}}
  head_015:  {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [-0.15, 0.0, 0.0]}}
  head_020:  {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [-0.20, 0.0, 0.0]}}
  head_025:  {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [-0.25, 0.0, 0.0]}}
  head_030:  {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [-0.30, 0.0, 0.0]}}
  head_035:  {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [-0.35, 0.0, 0.0]}}
  head_040:  {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [-0.40, 0.0, 0.0]}}
  head_050:  {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [-0.50, 0.0, 0.0]}}
  cross_005: {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [0.0, 0.0, 0.05]}}
  cross_010: {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [0.0, 0.0, 0.10]}}
  cross_015: {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [0.0, 0.0, 0.15]}}
  cross_020: {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [0.0, 0.0, 0.20]}}
  cross_025: {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [0.0, 0.0, 0.25]}}
  cross_030: {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [0.0, 0.0, 0.30]}}
  cross_035: {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [0.0, 0.0, 0.35]}}
  cross_040: {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [0.0, 0.0, 0.40]}}
  cross_050: {task: transit, seconds: 2000, seed: 0, options: {waypoints: [[400.0, 0.0]], current: [0.0, 0.0, 0.50]}}

# column NAME.METRIC: scenario NAME's metric
metrics: [
  still.range_per_energy, still.route_progress, still.energy_used, still.reached, still.mission_time, still.propeller_time, still.surfacings, still.max_cross_track,
  head_005.range_per_energy, head_005.route_progress, head_005.energy_used, head_005.reached, head_005.mission_time, head_005.propeller_time, head_005.surfacings, head_005.max_cross_track,
  head_010.range_per_energy, head_010.route_progress, head_010.energy_used, head_010.reached, head_010.mission_time, head_010.propeller_time, head_010.surfacings, head_010.max_cross_track,
  head_015.range_per_energy, head_015.route_progress, head_015.energy_used, head_015.reached, head_015.mission_time, head_015.propeller_time, head_015.surfacings, head_015.max_cross_track,
  head_020.range_per_energy, head_020.route_progress, head_020.energy_used, head_020.reached, head_020.mission_time, head_020.propeller_time, head_020.surfacings, head_020.max_cross_track,
  head_025.range_per_energy, head_025.route_progress, head_025.energy_used, head_025.reached, head_025.mission_time, head_025.propeller_time, head_025.surfacings, head_025.max_cross_track,
  head_030.range_per_energy, head_030.route_progress, head_030.energy_used, head_030.reached, head_030.mission_time, head_030.propeller_time, head_030.surfacings, head_030.max_cross_track,
  head_035.range_per_energy, head_035.route_progress, head_035.energy_used, head_035.reached, head_035.mission_time, head_035.propeller_time, head_035.surfacings, head_035.max_cross_track,
  head_040.range_per_energy, head_040.route_progress, head_040.energy_used, head_040.reached, head_040.mission_time, head_040.propeller_time, head_040.surfacings, head_040.max_cross_track,
  head_050.range_per_energy, head_050.route_progress, head_050.energy_used, head_050.reached, head_050.mission_time, head_050.propeller_time, head_050.surfacings, head_050.max_cross_track,
  cross_005.range_per_energy, cross_005.route_progress, cross_005.energy_used, cross_005.reached, cross_005.mission_time, cross_005.propeller_time, cross_005.surfacings, cross_005.max_cross_track,
  cross_010.range_per_energy, cross_010.route_progress, cross_010.energy_used, cross_010.reached, cross_010.mission_time, cross_010.propeller_time, cross_010.surfacings, cross_010.max_cross_track,
  cross_015.range_per_energy, cross_015.route_progress, cross_015.energy_used, cross_015.reached, cross_015.mission_time, cross_015.propeller_time, cross_015.surfacings, cross_015.max_cross_track,
  cross_020.range_per_energy, cross_020.route_progress, cross_020.energy_used, cross_020.reached, cross_020.mission_time, cross_020.propeller_time, cross_020.surfacings, cross_020.max_cross_track,
  cross_025.range_per_energy, cross_025.route_progress, cross_025.energy_used, cross_025.reached, cross_025.mission_time, cross_025.propeller_time, cross_025.surfacings, cross_025.max_cross_track,
  cross_030.range_per_energy, cross_030.route_progress, cross_030.energy_used, cross_030.reached, cross_030.mission_time, cross_030.propeller_time, cross_030.surfacings, cross_030.max_cross_track,
  cross_035.range_per_energy, cross_035.route_progress, cross_035.energy_used, cross_035.reached, cross_035.mission_time, cross_035.propeller_time, cross_035.surfacings, cross_035.max_cross_track,
  cross_040.range_per_energy, cross_040.route_progress, cross_040.energy_used, cross_040.reached, cross_040.mission_time, cross_040.propeller_time, cross_040.surfacings, cross_040.max_cross_track,
  cross_050.range_per_energy, cross_050.route_progress, cross_050.energy_used, cross_050.reached, cross_050.mission_time, cross_050.propeller_time, cross_050.surfacings, cross_050.max_cross_track]

sampler: {kind: grid}

report:
  analysis: transit_energy     # findings, tables and plots against the current speed
