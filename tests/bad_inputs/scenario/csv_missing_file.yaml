name: csv_missing_file
system: closed_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: table, file: ../csv/missing_file.csv, column: x_ref}
