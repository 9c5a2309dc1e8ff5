within BuildTests.Features;
model BoundParameter "A parameter bound to another stays consistent when the free one is set"
  parameter Real a(unit = "1/s") = 1.0 "free parameter";
  parameter Real b(unit = "1/s") = 2*a "bound parameter (not exposed)";
  output Real x(start = 1.0, fixed = true) "x(t) = exp(-b t)";
equation
  der(x) = -b*x;
end BoundParameter;
