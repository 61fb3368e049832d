name: csv_no_time
system: closed_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: table, file: ../csv/no_time.csv, column: x_ref}
