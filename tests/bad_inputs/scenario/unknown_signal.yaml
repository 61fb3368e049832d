name: unknown_signal
system: closed_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: sawtooth, amplitude: 1 mm, frequency: 2 Hz}
