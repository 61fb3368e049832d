name: unknown_key
system: closed_loop
stop_time: 0.1 s
master: {algorithm: jacobi, stpe: 1e-4 s}
