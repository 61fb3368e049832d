model UnknownClass "a component of a class nobody defined"
  Pump pump;
  Real x(start = 0);
equation
  der(x) = -x;
end UnknownClass;
