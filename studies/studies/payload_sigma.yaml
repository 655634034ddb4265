# An unknown payload at the end point (0-5 kg on the 6 kg link 2; the controllers keep the
# nominal arm) against the sampling period σ (0.5-5 ms), every law, 10 disturbance seeds.
# 6 × 5 × 3 × 2 × 10 = 1,800 runs (both lag models) of the full 40 s (two trajectory periods, so the last-period
# figure is the steady state) of Simulation 1.
# Measured on 2 cores (--no-plots, two runs): 32-34 s wall.
#   target/release/rodr-study studies/studies/payload_sigma.yaml --out /tmp/payload_sigma
name: payload_sigma
axes:
  controller: [rodr, rtomndr, pd]
  lag_model: [none, armature]       # each law paper-faithful, and told the armature rule's lag
  scenario: paper-sim1
  payload_kg: {from: 0, to: 5, step: 1}
  sigma_s: [0.0005, 0.001, 0.002, 0.003, 0.005]
  duration_s: 40
  seed: {from: 0, to: 9}
