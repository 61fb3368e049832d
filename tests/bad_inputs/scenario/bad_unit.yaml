name: bad_unit
system: closed_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: step, time: 0.05 s, height: 20 furlongs}
