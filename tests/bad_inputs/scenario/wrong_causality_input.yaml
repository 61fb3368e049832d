name: wrong_causality_input
system: closed_loop
stop_time: 0.1 s
inputs:
  LoadBench.x: {signal: step, height: 1 mm}
