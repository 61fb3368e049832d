name: negative_step
system: closed_loop
stop_time: 0.1 s
master: {algorithm: gauss-seidel, step: -1e-4 s}
