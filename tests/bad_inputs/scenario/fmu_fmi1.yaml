name: fmu_fmi1
system: closed_loop
fmus:
  Controller: ../fmu/fmi1.fmu
stop_time: 0.01 s
