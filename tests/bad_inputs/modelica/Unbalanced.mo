model Unbalanced "two unknowns, one equation"
  Real x(start = 0);
  Real y;
equation
  der(x) = -x;
end Unbalanced;
