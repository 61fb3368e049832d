model Unsupported "an algorithm section"
  Real x(start = 0);
  Real y;
algorithm
  y := 2 * x;
equation
  der(x) = 1 - y;
end Unsupported;
