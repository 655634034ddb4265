# Speed check: 100 runs of the paper's Simulation 1 (40 s, σ = 1 ms, disturbance on),
# RODR, seeds 0-99.
#   /usr/bin/time -v target/release/rodr-study studies/studies/bench100.yaml --out /tmp/bench100
name: bench100
axes:
  controller: rodr
  scenario: paper-sim1
  duration_s: 40
  seed: {from: 0, to: 99}
