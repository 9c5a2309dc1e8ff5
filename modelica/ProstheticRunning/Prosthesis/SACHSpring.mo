within ProstheticRunning.Prosthesis;
model SACHSpring "SACH foot as a nonlinear ankle spring (Eq. 6): tau = -(acoef*theta^2 + bcoef*theta + ccoef)*theta - d*omega"
  extends ProstheticRunning.Interfaces.PartialAnkleUnit;
  // Ka(theta) = acoef theta^2 + bcoef theta + ccoef (the paper's a, b, c; renamed because the channel output is
  // called b). Reported stiffness k = -d(tau)/d(theta) = 3 acoef theta^2 + 2 bcoef theta + ccoef, damping b = d.
  // Optional heel damping d (0 = off). Defaults: a linear 400 N.m/rad foot (assumption, order of a running ankle's
  // quasi-stiffness), to be tuned (Eq. 7).
  parameter Real acoef(unit = "N.m/rad3") = 0 "Quadratic coefficient of the stiffness Ka (paper: a)";
  parameter Real bcoef(unit = "N.m/rad2") = 0 "Linear coefficient of the stiffness Ka (paper: b)";
  parameter Real ccoef(unit = "N.m/rad") = 400 "Constant coefficient of the stiffness Ka (paper: c)";
  parameter Real d(unit = "N.m.s/rad") = 0 "Viscous heel damping (0 = off)";
  Real Ka(unit = "N.m/rad") "Secant stiffness Ka(theta)";
equation
  Ka = acoef * theta * theta + bcoef * theta + ccoef;
  tau0 = -Ka * theta - d * omega;
  k = 3 * acoef * theta * theta + 2 * bcoef * theta + ccoef;
  b = d;
  annotation(experiment(StopTime = 1.0));
end SACHSpring;
