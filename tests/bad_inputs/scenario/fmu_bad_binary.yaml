name: fmu_bad_binary
system: closed_loop
fmus:
  Controller: ../fmu/bad_binary.fmu
stop_time: 0.01 s
