within BuildTests.Features;
partial model PartialDecay "Base class with a parameter"
  parameter Real k(unit = "1/s") = 1.0 "rate";
  output Real x(start = 1.0, fixed = true) "state";
end PartialDecay;
