name: step_too_long
system: closed_loop
stop_time: 0.01 s
master: {step: 1 s}
