name: csv_empty
system: closed_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: table, file: ../csv/empty.csv, column: x_ref}
