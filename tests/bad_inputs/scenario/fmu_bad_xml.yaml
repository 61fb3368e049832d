name: fmu_bad_xml
system: closed_loop
fmus:
  Controller: ../fmu/bad_xml.fmu
stop_time: 0.01 s
