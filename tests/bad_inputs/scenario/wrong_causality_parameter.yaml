name: wrong_causality_parameter
system: closed_loop
stop_time: 0.1 s
parameters:
  Hydraulics.p_a: 10 bar
