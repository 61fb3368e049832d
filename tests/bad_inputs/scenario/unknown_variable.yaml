name: unknown_variable
system: closed_loop
stop_time: 0.1 s
parameters:
  LoadBench.J_lod: 0.32 kg.m2
