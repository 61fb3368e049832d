name: missing_signal_key
system: closed_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: sine, amplitude: 1 mm}
