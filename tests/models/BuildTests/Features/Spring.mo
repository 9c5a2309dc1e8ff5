within BuildTests.Features;
model Spring "Linear spring to a fixed point at s = 0"
  parameter Real c(unit = "N/m") = 1.0 "stiffness";
  Flange a "flange";
equation
  a.f = c*a.s; // force into the spring: the mass feels -c*s
end Spring;
