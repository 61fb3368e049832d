within EHA.Utilities;
function interpolate2D "Bilinear interpolation in a 2-D table, clamped to the grid"
  input Real x1[:] "grid of the first argument (table rows), strictly increasing, at least 2 points";
  input Real x2[:] "grid of the second argument (table columns), strictly increasing, at least 2 points";
  input Real table[size(x1, 1), size(x2, 1)] "table[i, j] = value at (x1[i], x2[j])";
  input Real u1 "first argument";
  input Real u2 "second argument";
  output Real y "interpolated value";
protected
  Integer n1 = size(x1, 1);
  Integer n2 = size(x2, 1);
  Integer i = 1 "row of the cell holding (u1, u2)";
  Integer j = 1 "column of the cell holding (u1, u2)";
  Real v1 "u1 clamped to the grid";
  Real v2 "u2 clamped to the grid";
  Real t1 "relative position of v1 inside its interval";
  Real t2 "relative position of v2 inside its interval";
algorithm
  v1 := min(max(u1, x1[1]), x1[n1]);
  v2 := min(max(u2, x2[1]), x2[n2]);
  i := 1;
  for k in 1:n1 - 1 loop
    if v1 >= x1[k] then
      i := k;
    end if;
  end for;
  j := 1;
  for k in 1:n2 - 1 loop
    if v2 >= x2[k] then
      j := k;
    end if;
  end for;
  t1 := (v1 - x1[i])/(x1[i + 1] - x1[i]);
  t2 := (v2 - x2[j])/(x2[j + 1] - x2[j]);
  y := (1 - t1)*(1 - t2)*table[i, j] + t1*(1 - t2)*table[i + 1, j]
     + (1 - t1)*t2*table[i, j + 1] + t1*t2*table[i + 1, j + 1];
end interpolate2D;
