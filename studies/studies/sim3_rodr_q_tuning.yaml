# Tuning RODR's Q for Simulation 3's fair row (docs/STUDIES.md): the paper's Q = 1e8·I, R = I
# leaves RODR's position pole at ~0.999 per ms (a ~1 s time constant, 7.9 s to the 1 mm tube);
# RTOMNDR reaches it in ~1 s. Q's position entries × scale (time constant 1/√scale s), both lag models, on seeds 10-14, which
# no reported figure uses. The rule, fixed before the run: for each lag model, the largest
# scale with no run chattering or unsettled; sim3_rodr_fast.yaml reports both picks on seeds 0-4.
# Measured on 2 cores (--no-plots, two runs): 1.1-1.5 s wall.
#   target/release/rodr-study studies/studies/sim3_rodr_q_tuning.yaml --out /tmp/q-tuning
name: sim3_rodr_q_tuning
axes:
  controller: [rodr]
  lag_model: [none, armature]
  lq_q_position_scale: {from: 1, to: 4096, steps: 7, log: true}
  duration_s: 40
  seed: {from: 10, to: 14}
