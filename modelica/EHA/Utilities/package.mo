within EHA;
package Utilities "Portable helper functions"
  // interpolate1D and interpolate2D are real Modelica functions (algorithm + for
  // loops, no while) so that any Modelica tool can use them.  The project's
  // pymoca-based builder recognises calls to exactly these two names and maps them
  // onto a native implementation with the same semantics (piecewise linear,
  // clamped to the grid), because pymoca cannot inline algorithm functions.
end Utilities;
