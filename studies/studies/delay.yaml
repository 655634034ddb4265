# Actuation delay d (each command acts d after its sample; the plant holds the previous one
# until then), 0 to σ = 1 ms, with and without telling the laws (compensate_delay: RODR's
# time-delay estimate then books the period as V_{k-2} over d and V_{k-1} over σ − d and its
# gain is designed on the delay-augmented model; RTOMNDR's estimate and deadbeat know d);
# every law, 3 seeds, 40 s.
# Measured on 2 cores (--no-plots, two runs): 5.3-6.1 s wall.
#   target/release/rodr-study studies/studies/delay.yaml --out /tmp/delay
name: delay
axes:
  controller: [rodr, rtomndr, pd]
  lag_model: [none, armature]       # each law paper-faithful, and told the armature rule's lag
  actuation_delay_s: [0, 0.0002, 0.0004, 0.0006, 0.0008, 0.0009, 0.001]
  compensate_delay: [false, true]
  duration_s: 40
  seed: {from: 0, to: 2}
