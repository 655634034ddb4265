# Simulation 3 at equal speed: RODR with Q's position entries × 256 and × 1024 (a position time
# constant of 1/16 s and 1/32 s instead of the paper's 1 s), chosen on seeds 10-14 by
# sim3_rodr_q_tuning.yaml's rule (for each lag model the largest scale of 1, 4, ..., 4096 with
# no run chattering or unsettled: 256 without a lag model, 1024 with it), reported here on
# seeds 0-4 for both lag models.
# Measured on 2 cores (--no-plots, two runs): 0.4 s wall.
#   target/release/rodr-study studies/studies/sim3_rodr_fast.yaml --out /tmp/sim3-fast
name: sim3_rodr_fast
axes:
  controller: [rodr]
  lag_model: [none, armature]
  lq_q_position_scale: [256, 1024]
  duration_s: 40
  seed: {from: 0, to: 4}
