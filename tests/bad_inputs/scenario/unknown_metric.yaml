name: unknown_metric
system: closed_loop
stop_time: 0.1 s
checks:
  - {metric: rise_tme, signal: LoadBench.x, max: 0.1 s}
