name: csv_text_field
system: closed_loop
stop_time: 0.1 s
inputs:
  Controller.x_ref: {signal: table, file: ../csv/text_field.csv, column: x_ref}
