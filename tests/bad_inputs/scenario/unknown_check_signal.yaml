name: unknown_check_signal
system: closed_loop
stop_time: 0.1 s
checks:
  - {metric: max, signal: LoadBench.xx, max: 1 mm}
