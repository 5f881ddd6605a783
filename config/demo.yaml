# `make demo` / `hot demo`: design a TorqueBolt tool from scratch on this machine.
task: torque_bolt
workers: 2          # local processes; the demo machine has 2 cores
budget: 2000        # evaluations at most; the run stops at the first success
calibration: 100    # uniformly random structures before BASS takes over
seed: 8
execute_on_arm: true
