within BuildTests.Features;
model Mass "Sliding mass with one flange"
  parameter Real m(unit = "kg") = 1.0 "mass";
  Flange a "flange";
  Real s(unit = "m", start = 1.0, fixed = true) "position";
  Real v(unit = "m/s", start = 0.0, fixed = true) "velocity";
equation
  a.s = s;
  der(s) = v;
  m*der(v) = a.f;
end Mass;
