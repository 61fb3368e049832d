name: fmu_not_a_zip
system: closed_loop
fmus:
  Controller: ../fmu/not_a_zip.fmu
stop_time: 0.01 s
