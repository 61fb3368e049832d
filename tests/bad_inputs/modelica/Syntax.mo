model Syntax "a missing semicolon after the declaration of x"
  Real x(start = 0)
  parameter Real k = 2;
equation
  der(x) = -k * x;
end Syntax;
