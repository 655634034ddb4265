# The paper's Simulation 3 (section 6): Simulation 1's conditions ("all conditions including the initial
# errors are given the same as simulation 1") with the RTOMNDR law (docs/RTOMNDR.md): P(0) = [1, 1] m at
# rest, disturbance ±4 V every 2 s (seed 0), nominal model at 95 % of the real values, σ = 1 ms, 40 s,
# lockstep.
# One file for both nodes: each reads its own section (ROS 2 params-file format).
rodr_controller:
  ros__parameters:
    use_sim_time: true
    sigma_s: 0.001
    lq:
      q_diag: [1.0e8, 1.0e8, 1.0e8, 1.0e8]
      r_diag: [1.0, 1.0]
    voltage_limit_v: 40.0
    joint_names: [joint1, joint2]
    controller: rtomndr
    rtomndr:
      link_mass_kg: [14.25, 5.7]      # 0.95 × Table 1
      link_length_m: [0.95, 0.95]
      link_com_m: [0.475, 0.475]
      link_inertia_kgm2: [4.75, 1.9]
      # The paper's law has no lag model (0): it chatters at the limit against the armature's
      # L/R. The lag-aware law (docs/RTOMNDR.md): 0.000415, the armature rule's lag for
      # Table 2's motors (rodr_controller::armature_lag).
      lag_s: 0.0
    trajectory:
      kind: harmonic            # eq. (57): q_d = [cos(0.1πt), cos(0.1πt)]
      offset_rad: [0.0, 0.0]
      amplitude_rad: [1.0, 1.0]
      frequency_hz: [0.05, 0.05]
      phase_rad: [0.0, 0.0]
      blend_s: 2.0
arm_plant_sim:
  ros__parameters:
    use_sim_time: true
    sigma_s: 0.001
    voltage_limit_v: 40.0
    disturbance:
      amplitude_v: 4.0
      hold_s: 2.0
      seed: 0
    initial:
      end_point_m: [1.0, 1.0]   # q(0) = [0, π/2]
      positions_rad: []
      velocities_radps: [0.0, 0.0]
    integrator:
      substeps: 10
      steps_per_time_constant: 3.0
    duration_s: 40.0
    joint_names: [joint1, joint2]
