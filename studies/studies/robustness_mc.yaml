# Monte-Carlo: 100 arms drawn uniformly (payload 0-3 kg, L 0.5-2 mH, nominal rotor inertia
# Ĵ_m × 0.8-1.25, disturbance amplitude 0-6 V, any seed), each run by RODR and RTOMNDR (paired:
# both laws see the same 100 draws), 40 s.
# Measured on 2 cores (--no-plots, two runs): 8.1-8.3 s wall.
#   target/release/rodr-study studies/studies/robustness_mc.yaml --out /tmp/robustness_mc
name: robustness_mc
mode: monte_carlo
nominal_fields: [rotor_inertia]
draws: 100
draw_seed: 2026
axes:
  controller: [rodr, rtomndr]
  lag_model: [none, armature]       # each law paper-faithful, and told the armature rule's lag
  payload_kg: {from: 0, to: 3}
  inductance_h: {from: 0.0005, to: 0.002}
  nominal_scale: {from: 0.8, to: 1.25}
  disturbance_v: {from: 0, to: 6}
  seed: {from: 0, to: 1000000}
  duration_s: 40
