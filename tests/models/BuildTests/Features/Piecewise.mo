within BuildTests.Features;
model Piecewise "if-expression and a function with an if-statement: x(t) = t for t < 1, then 1"
  output Real x(start = 0.0, fixed = true) "state";
  output Real y "ramp clipped by a function";
equation
  der(x) = if time < 1.0 then 1.0 else 0.0;
  y = BuildTests.contactForce(-time, 0.0, 1.0, 0.0);
end Piecewise;
