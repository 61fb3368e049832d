name: missing_required
system: closed_loop
inputs:
  Controller.x_ref: {signal: step, height: 20 mm}
