# The time-delay-estimation condition put to the runs (docs/STUDIES.md): ρ = Ĝ⁻¹G(q) reaches 0.31
# on the paper's arm, so ‖I − ρ‖ < 1 (in its spectral form at frozen q) holds up to a nominal
# rotor-inertia scale of 2/0.31 = 6.45 (closed_loop::tde_condition). RODR told the armature's lag
# (the form whose break the condition could explain) around that edge, at the paper's L = 1 mH
# and at L = 0.1 mH; 3 seeds, 40 s.
# Measured on 2 cores (--no-plots): ~4 s wall.
#   target/release/rodr-study studies/studies/tde_edge.yaml --out /tmp/tde-edge
name: tde_edge
nominal_fields: [rotor_inertia]
axes:
  controller: [rodr]
  inductance_h: [0.0001, 0.001]
  nominal_scale: [5.0, 5.62, 6.0, 6.4, 7.0, 8.0]
  lag_model: [none, armature]
  duration_s: 40
  seed: {from: 0, to: 2}
