# Example for launch_scripts/hardware.sh: the controller in real time against a driver.
# Replace the nominal motor model with your motors' data sheet values (the law needs no arm model)
# and check joint_names against your driver's /joint_states.
rodr_controller:
  ros__parameters:
    use_sim_time: false
    sigma_s: 0.001
    joint_names: [joint1, joint2]
    voltage_limit_v: 24.0        # below the driver's own limit
    state_timeout_s: 0.05        # older joint states command 0 V
    nominal:
      resistance_ohm: [1.52, 1.52]
      torque_constant: [0.247, 0.247]
      back_emf: [0.247, 0.247]
      rotor_inertia: [0.00019, 0.00019]
      rotor_damping: [0.00077615, 0.001311]
      gear_ratio: [0.0088110, 0.0176887]
    trajectory:
      kind: harmonic
      offset_rad: [0.0, 0.0]
      amplitude_rad: [0.2, 0.2]  # start small on real hardware
      frequency_hz: [0.05, 0.05]
      phase_rad: [0.0, 0.0]
      blend_s: 2.0
