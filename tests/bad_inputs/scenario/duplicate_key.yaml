name: duplicate_key
system: closed_loop
stop_time: 0.1 s
stop_time: 0.2 s
