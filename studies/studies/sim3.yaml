# Simulation 3 made fair (docs/STUDIES.md): RODR and RTOMNDR on Simulation 1's conditions, each
# in its paper-faithful form (lag_model none: no lag model) and lag-aware (lag_model armature:
# both told the same lag, λ = τ tanh(σ/2τ) = 0.415 ms for τ = L/R = 0.625 ms, the rule of
# rodr_controller::armature_lag, fixed before any run). The paper's Q = 1e8·I, R = I for RODR;
# its faster-Q rows are sim3_rodr_fast.yaml. Seeds 0-4; nothing here is tuned.
# Measured on 2 cores (--no-plots, two runs): 0.5 s wall.
#   target/release/rodr-study studies/studies/sim3.yaml --out /tmp/sim3
name: sim3
axes:
  controller: [rodr, rtomndr]
  lag_model: [none, armature]
  duration_s: 40
  seed: {from: 0, to: 4}
