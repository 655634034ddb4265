# The refutation run of the rotor-inertia finding (docs/STUDIES.md, "Nominal-model error"): the
# same sweep of the nominal rotor inertia as nominal_scale.yaml (Ĵ_m = 0.95 × scale × J_m), at
# the paper's L = 1 mH and at L = 0.1 mH (L/R = 0.0625 ms, far below σ). If an over-estimated
# inertia broke RODR by itself, it would break at both; if the armature's lag is what breaks it,
# RODR holds at 0.1 mH. RODR only, 5 seeds, 40 s.
#   target/release/rodr-study studies/studies/nominal_scale_low_l.yaml --out /tmp/nominal_scale_low_l
name: nominal_scale_low_l
nominal_fields: [rotor_inertia]
axes:
  controller: [rodr]
  lag_model: [none, armature]       # each law paper-faithful, and told the armature rule's lag
  inductance_h: [0.0001, 0.001]
  nominal_scale: {from: 0.1, to: 10, steps: 9, log: true}
  duration_s: 40
  seed: {from: 0, to: 4}
