# The real-time configuration of the simulated pair (`paper_sim.sh --realtime` adds this file after
# the scenario's), measured with bench/realtime_tracking.sh (README, "Real time").
#
# The actuation contract: the driver applies each command a fixed 0.6 ms after the sample it
# answers (late ones on arrival) and holds it while no new one comes; the controller's law knows
# that delay (actuation_delay_s) and designs its LQ gain on the model augmented with the previous
# command (lq.design). Every thread of both nodes runs SCHED_FIFO 50 (RustDDS's threads carry each
# sample too), and both busy-wait the last 150 µs before a sample is due (a sleep here wakes
# ~80 µs late). Without the privilege for SCHED_FIFO the nodes warn and go on.
rodr_controller:
  ros__parameters:
    actuation_delay_s: 0.0006
    lq:
      design: delay_augmented
    realtime:
      priority: 50
      spin_us: 150
arm_plant_sim:
  ros__parameters:
    actuation:
      mode: fixed_delay
      delay_s: 0.0006
    realtime:
      priority: 50
      spin_us: 150
