name: stop_before_start
system: closed_loop
start_time: 0.2 s
stop_time: 0.1 s
