name: incompatible_unit
system: closed_loop
stop_time: 0.1 s
parameters:
  LoadBench.J_load: 0.32 m
