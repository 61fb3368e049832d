name: fmu_truncated
system: closed_loop
fmus:
  Controller: ../fmu/truncated.fmu
stop_time: 0.01 s
