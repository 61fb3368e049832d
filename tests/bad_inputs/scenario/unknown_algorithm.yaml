name: unknown_algorithm
system: closed_loop
stop_time: 0.1 s
master: {algorithm: newton}
