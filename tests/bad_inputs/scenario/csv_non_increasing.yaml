name: csv_non_increasing
system: closed_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: table, file: ../csv/non_increasing.csv, column: x_ref}
