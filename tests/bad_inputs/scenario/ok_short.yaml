name: ok_short
about: a valid short scenario, used by the command-line cases (--set) of the corpus
system: closed_loop
stop_time: 0.005 s
