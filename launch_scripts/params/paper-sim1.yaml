# The paper's Simulation 1 (section 6): P(0) = [1, 1] m at rest, disturbance ±4 V every 2 s (seed 0),
# nominal model at 95 % of the real values, Q = 1e8·I, R = I, σ = 1 ms, 40 s, lockstep.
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
