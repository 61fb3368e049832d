name: tab_indent
system: closed_loop
stop_time: 0.1 s
master:
	step: 1e-4 s
