name: csv_against_missing_column
system: closed_loop
stop_time: 0.01 s
checks:
  - {metric: nrmse, signal: x, against: ../csv/missing_column.csv, column: p_a, max: 10 %}
