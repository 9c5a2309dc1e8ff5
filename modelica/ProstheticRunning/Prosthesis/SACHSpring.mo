within ProstheticRunning.Prosthesis;
model SACHSpring "SACH foot as a nonlinear ankle spring (Eq. 6): tau = -(acoef*u^2 + bcoef*u + ccoef)*u - d*omega, u = theta - theta0"
  extends ProstheticRunning.Interfaces.PartialAnkleUnit;
  // Ka(u) = acoef u^2 + bcoef u + ccoef with u = theta - theta0 (the paper's a, b, c; renamed because the channel
  // output is called b). theta0 is the spring's neutral (unloaded) angle: 0 gives the paper's law unchanged, a
  // negative theta0 a foot that rests plantarflexed. Reported stiffness k = -d(tau)/d(theta) =
  // 3 acoef u^2 + 2 bcoef u + ccoef, damping b = d. Optional viscous damping d (0 = off; foam SACH heels
  // dissipate). Defaults: a linear 400 N.m/rad foot neutral at 0 (assumption, order of a running ankle's
  // quasi-stiffness), to be tuned (Eq. 7).
  parameter Real acoef(unit = "N.m/rad3") = 0 "Quadratic coefficient of the stiffness Ka (paper: a)";
  parameter Real bcoef(unit = "N.m/rad2") = 0 "Linear coefficient of the stiffness Ka (paper: b)";
  parameter Real ccoef(unit = "N.m/rad") = 400 "Constant coefficient of the stiffness Ka (paper: c)";
  parameter Real d(unit = "N.m.s/rad", min = 0) = 0 "Viscous damping (0 = off)";
  parameter Real theta0(unit = "rad") = 0 "Neutral (unloaded) ankle angle of the spring, dorsiflexion + (0 = the paper's law)";
  Real u(unit = "rad") "Spring deflection from the neutral angle, theta - theta0";
  Real Ka(unit = "N.m/rad") "Secant stiffness Ka(u)";
equation
  u = theta - theta0;
  Ka = acoef * u * u + bcoef * u + ccoef;
  tau0 = -Ka * u - d * omega;
  k = 3 * acoef * u * u + 2 * bcoef * u + ccoef;
  b = d;
  annotation(experiment(StopTime = 1.0));
end SACHSpring;
