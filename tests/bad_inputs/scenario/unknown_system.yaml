name: unknown_system
system: closed_lop
stop_time: 0.1 s
