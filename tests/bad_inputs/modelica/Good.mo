model Good "a first-order lag (used by the .mos and unknown-class cases)"
  input Real u;
  output Real y;
  parameter Real tau = 0.1;
  Real x(start = 0);
equation
  der(x) = (u - x) / tau;
  y = x;
end Good;
