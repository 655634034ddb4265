# All six nominal motor fields (R̂, K̂_m, K̂_b, Ĵ_m, B̂_m, r̂) × the same scale, 0.1 to 10.
# RODR's nominal model in joint coordinates depends only on ratios (R̂Ĵ_m/(K̂_m r̂),
# R̂B̂_m/(K̂_m r̂), K̂_b/r̂), which a common scale leaves unchanged: its rows agree to rounding
# (relative differences <= 5e-11) for every scale. RTOMNDR adds the (unscaled) link model D̂(q), so it does see the scale.
# Measured on 2 cores (--no-plots, two runs): 1.3-1.6 s wall.
#   target/release/rodr-study studies/studies/nominal_scale_all.yaml --out /tmp/nominal_scale_all
name: nominal_scale_all
axes:
  controller: [rodr, rtomndr]
  lag_model: [none, armature]       # each law paper-faithful, and told the armature rule's lag
  nominal_scale: {from: 0.1, to: 10, steps: 5, log: true}
  duration_s: 40
  seed: {from: 0, to: 2}
