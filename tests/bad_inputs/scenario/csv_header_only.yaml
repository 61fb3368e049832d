name: csv_header_only
system: closed_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: table, file: ../csv/header_only.csv, column: x_ref}
