within ProstheticRunning.Prosthesis;
model KelvinVoigtHeel "Kelvin-Voigt foam heel (spring + damper), engaged in plantarflexion below thetaHeel, plus a linear keel"
  extends ProstheticRunning.Interfaces.PartialAnkleUnit;
  // Heel (theta < thetaHeel, compression): tau = -kHeel*(theta - thetaHeel) - dHeel*omega;
  // keel (all angles): tau = -kKeel*(theta - thetaHeel). Set kKeel = 0 for a heel-only element and
  // heelOnly = 0 for a plain (two-sided) Kelvin-Voigt element.
  parameter Real kHeel(unit = "N.m/rad", min = 0) = 600 "Heel spring stiffness";
  parameter Real dHeel(unit = "N.m.s/rad", min = 0) = 5 "Heel damper coefficient";
  parameter Real kKeel(unit = "N.m/rad", min = 0) = 300 "Keel (forefoot) stiffness, acts at all angles";
  parameter Real thetaHeel(unit = "rad") = 0 "Angle at which the heel starts to compress";
  parameter Real heelOnly(unit = "1", min = 0, max = 1) = 1 "1: heel element acts only in compression (theta < thetaHeel); 0: always";
  Real engaged(unit = "1") "Heel element engaged (1) or not (0)";
equation
  engaged = if heelOnly > 0.5 and theta >= thetaHeel then 0 else 1;
  tau0 = -engaged * (kHeel * (theta - thetaHeel) + dHeel * omega) - kKeel * (theta - thetaHeel);
  k = engaged * kHeel + kKeel;
  b = engaged * dHeel;
  annotation(experiment(StopTime = 1.0));
end KelvinVoigtHeel;
