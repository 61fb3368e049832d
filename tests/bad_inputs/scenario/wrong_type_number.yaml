name: wrong_type_number
system: closed_loop
stop_time: fast
