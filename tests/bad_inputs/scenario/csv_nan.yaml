name: csv_nan
system: closed_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: table, file: ../csv/nan.csv, column: x_ref}
