# Fixed wings against no wings (section IV.C, Fig. 4): lift slope Y'a from 4 (no wings) to 11 (wings).
name: wings
description: >
  Section IV.C and Fig. 4: "the attitude control capability with deflectable rudders is
  largely improved and the overshoot and oscillation are eliminated while using fixed
  wings". Thrust mode at 800 rev/min from u0 = 0.01 m/s, dB = dlp = delta_r = delta_v = 0,
  elevator held at delta_h (Fig. 4's set-up); the lift slope Y'a runs from 4 (no wings)
  to 11 (wings) with every other coefficient unchanged, as in the paper. The pitch
  response of a 100 s MuJoCo run gives overshoot, settling time (2 % band) and the pitch
  reached per elevator angle.
seed: 0

design:
  coefficients.Ya: {range: [4.0, 11.0], levels: 8}
  elevator:                     # rad
    set: [scenarios.step.controls.delta_h]
    values: [0.05, 0.1, 0.15, 0.2, 0.25]

scenarios:
  step:
    simulate:
      controls: {n: 13.333333333333334, delta_h: 0.1}    # 800 rev/min
      duration: 100.0
      sample: 0.2
      timestep: 0.02                                     # a transient: docs/integrators.md
      u0: 0.01
      engine: mujoco
      settle_band: 0.02

metrics:
  overshoot: step.pitch_overshoot
  settling_time: step.settling_time
  rise_time: step.rise_time
  pitch_reached: step.pitch_reached
  pitch_peak: step.pitch_peak
  pitch_per_elevator: step.pitch_per_elevator
  speed: step.glide_speed
  pitch_authority: step.authority_f_r

sampler: {kind: grid}
objectives: {overshoot: minimize, pitch_per_elevator: maximize}

report:
  plots:
    - {kind: line, x: coefficients.Ya, y: overshoot, group: elevator, file: overshoot_vs_lift.png,
       title: "pitch overshoot against the lift slope Y'a"}
    - {kind: line, x: coefficients.Ya, y: settling_time, group: elevator, file: settling_vs_lift.png,
       title: "pitch settling time (2 %) against Y'a"}
    - {kind: line, x: elevator, y: pitch_reached, group: coefficients.Ya, file: pitch_vs_elevator.png,
       title: "pitch reached per elevator angle"}
    - {kind: pareto, x: overshoot, y: pitch_per_elevator, color: coefficients.Ya, file: pareto.png}
    - {kind: sensitivity}
  analysis: wings
