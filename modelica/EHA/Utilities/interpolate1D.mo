within EHA.Utilities;
function interpolate1D "Linear interpolation in a 1-D table, clamped to the grid"
  input Real x[:] "grid, strictly increasing, at least 2 points";
  input Real y[size(x, 1)] "values at the grid points";
  input Real u "argument";
  output Real yu "interpolated value";
protected
  Integer n = size(x, 1);
  Integer i = 1 "index of the left grid point of the interval holding u";
  Real uc "argument clamped to [x[1], x[n]]";
algorithm
  uc := min(max(u, x[1]), x[n]);
  i := 1;
  for k in 1:n - 1 loop
    if uc >= x[k] then
      i := k;
    end if;
  end for;
  yu := y[i] + (uc - x[i])/(x[i + 1] - x[i])*(y[i + 1] - y[i]);
end interpolate1D;
