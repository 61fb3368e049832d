name: wrong_type
system: closed_loop
stop_time: 0.1 s
record: LoadBench.x
