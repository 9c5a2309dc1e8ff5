within BuildTests.Features;
model Decay "Arrays, a for-loop over equations and division: der(x[i]) = -x[i]/tauc[i]"
  parameter Real tauc[3](each unit = "s") = {0.5, 1.0, 2.0} "time constants";
  output Real x[3](start = {1.0, 2.0, 3.0}, each fixed = true) "decaying states";
equation
  for i in 1:3 loop
    der(x[i]) = -x[i]/tauc[i];
  end for;
end Decay;
