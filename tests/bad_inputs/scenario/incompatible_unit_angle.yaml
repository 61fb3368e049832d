name: incompatible_unit_angle
system: open_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: step, time: 0.05 s, height: 20 rpm}
