# The armature inductance L (the paper's design model neglects it; DESIGN.md's plant has
# L = 1 mH, L/R = 0.625 ms) from 0.25 to 8 mH, geometric steps, every law, 5 seeds, 40 s.
# Measured on 2 cores (--no-plots, two runs): 4.6-5.6 s wall.
#   target/release/rodr-study studies/studies/inductance.yaml --out /tmp/inductance
name: inductance
axes:
  controller: [rodr, rtomndr, pd]
  lag_model: [none, armature]       # each law paper-faithful, and told the armature rule's lag
  inductance_h: {from: 0.00025, to: 0.008, steps: 6, log: true}
  duration_s: 40
  seed: {from: 0, to: 4}
