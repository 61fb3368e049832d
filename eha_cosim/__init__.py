"""eha-cosim: Modelica -> FMI 2.0 co-simulation toolchain for a pump-controlled EHA."""

__version__ = "0.1.0"
