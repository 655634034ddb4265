# Nominal-model error: the controller's nominal rotor inertia Ĵ_m (the paper's nominal: 0.95 ×
# the real one) × 0.1 to 10, geometric; every law, 5 seeds, 40 s. The real arm is unchanged.
# (Scaling all six nominal fields together is nominal_scale_all.yaml: it leaves RODR's
# q-domain model R̂Ĵ/(K̂_m r̂), ... unchanged.)
# Measured on 2 cores (--no-plots, two runs): 5.3-6.8 s wall.
#   target/release/rodr-study studies/studies/nominal_scale.yaml --out /tmp/nominal_scale
name: nominal_scale
nominal_fields: [rotor_inertia]
axes:
  controller: [rodr, rtomndr, pd]
  lag_model: [none, armature]       # each law paper-faithful, and told the armature rule's lag
  nominal_scale: {from: 0.1, to: 10, steps: 9, log: true}
  duration_s: 40
  seed: {from: 0, to: 4}
