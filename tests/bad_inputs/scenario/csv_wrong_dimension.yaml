name: csv_wrong_dimension
system: closed_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: table, file: ../csv/wrong_dimension.csv, column: x_ref}
