name: unknown_fmu
system: closed_loop
stop_time: 0.1 s
record: [Pump.w]
