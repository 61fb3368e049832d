name: bad_step_multiple
system: closed_loop
stop_time: 0.01 s
master: {step: 1e-4 s, step_multiples: {Controller: 0}}
