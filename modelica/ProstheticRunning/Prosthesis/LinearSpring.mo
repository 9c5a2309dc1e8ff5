within ProstheticRunning.Prosthesis;
model LinearSpring "Linear torsional ankle spring: tau = -stiffness*(theta - thetaRest)"
  extends ProstheticRunning.Interfaces.PartialAnkleUnit;
  parameter Real stiffness(unit = "N.m/rad", min = 0) = 400 "Torsional stiffness";
  parameter Real thetaRest(unit = "rad") = 0 "Rest angle";
equation
  tau0 = -stiffness * (theta - thetaRest);
  k = stiffness;
  b = 0;
  annotation(experiment(StopTime = 1.0));
end LinearSpring;
