name: csv_unknown_unit
system: closed_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: table, file: ../csv/unknown_unit.csv, column: x_ref}
