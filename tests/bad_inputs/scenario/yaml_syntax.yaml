name: yaml_syntax
system: closed_loop
inputs:
  Controller.x_ref: {signal: step, height: 20 mm
stop_time: 0.1 s
