name: fmu_missing
system: closed_loop
fmus:
  Controller: ../fmu/missing.fmu
stop_time: 0.01 s
