name: fmu_no_binary
system: closed_loop
fmus:
  Controller: ../fmu/no_binary.fmu
stop_time: 0.01 s
