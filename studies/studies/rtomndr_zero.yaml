# An explanation put to the run that would refute it (docs/STUDIES.md): "RTOMNDR's deadbeat
# breaks once the lag it is told exceeds σ/2". Told δ = λ/σ, both lag-aware designs model the
# command as (1 − δ)V_k + δV_{k-1}, whose zero z = −δ/(1 − δ) leaves the unit circle at δ = 1/2.
# Here the armature is fast (L = 0.05 mH, L/R = 31 µs), so a compensated actuation delay d is
# almost exactly that two-tap model. Measured: RTOMNDR ok at every d from 0.3 to 0.8 ms
# (8e-6 - 2.3e-5 m), RODR too: the explanation is refuted. The deadbeat is state feedback on
# [E_k; W_{k-1}]; it places poles and cancels no zero. What breaks it elsewhere is a model that
# is not two-tap (the armature's lag after a delay, or L/R > σ, spreads a step over three or
# more periods).
# Measured on 2 cores (--no-plots, two runs): 6.8-7.1 s wall.
#   target/release/rodr-study studies/studies/rtomndr_zero.yaml --out /tmp/rtomndr-zero
name: rtomndr_zero
axes:
  controller: [rodr, rtomndr]
  inductance_h: 0.00005
  actuation_delay_s: [0.0003, 0.0004, 0.0005, 0.0006, 0.0007, 0.0008]
  compensate_delay: [true]
  lag_model: [armature]
  duration_s: 40
  seed: {from: 0, to: 2}
