name: unknown_top_key
system: closed_loop
stop_time: 0.1 s
paramters: {LoadBench.J_load: 0.32 kg.m2}
