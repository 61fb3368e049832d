name: fmu_no_model_description
system: closed_loop
fmus:
  Controller: ../fmu/no_model_description.fmu
stop_time: 0.01 s
