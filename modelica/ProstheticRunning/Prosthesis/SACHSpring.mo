within ProstheticRunning.Prosthesis;
model SACHSpring "SACH foot (Eq. 6) with a hysteretic foam heel: tau = -Ka(u)*u*(1 + hyst*tanh(u*omega/uwRef)) - d*omega, Ka = acoef*u^2 + bcoef*u + ccoef, u = theta - theta0"
  extends ProstheticRunning.Interfaces.PartialAnkleUnit;
  // Ka(u) = acoef u^2 + bcoef u + ccoef with u = theta - theta0 (the paper's a, b, c; renamed because the channel
  // output is called b). theta0 is the spring's neutral (unloaded) angle: 0 gives the paper's law unchanged, a
  // negative theta0 a foot that rests plantarflexed.
  // Foam hysteresis: the elastic torque -Ka u is scaled by (1 + hyst) while the foot is loaded (|u| growing,
  // u*omega > 0) and by (1 - hyst) while it unloads (u*omega < 0), blended smoothly by tanh(u*omega/uwRef) (no
  // events). A quasi-static loading cycle 0 -> A -> 0 then returns (1 - hyst)/(1 + hyst) of the work stored
  // (hyst = 0.35: 48 %), independent of the rate as in a foam's loss factor; d adds viscous loss. hyst = 0 (the default, so
  // existing parameter sets keep their meaning) and
  // d = 0 give the plain Eq. 6 spring. Ka itself must stay > 0 over the lock's range (acoef >= 0 and
  // bcoef^2 < 4 acoef ccoef gives Ka > 0 for every angle): the GA scenario checks it (scenarios/sach.toml).
  // Reported stiffness/damping are the exact derivatives of tau.
  parameter Real acoef(unit = "N.m/rad3") = 0 "Quadratic coefficient of the stiffness Ka (paper: a)";
  parameter Real bcoef(unit = "N.m/rad2") = 0 "Linear coefficient of the stiffness Ka (paper: b)";
  parameter Real ccoef(unit = "N.m/rad") = 400 "Constant coefficient of the stiffness Ka (paper: c)";
  parameter Real d(unit = "N.m.s/rad", min = 0) = 0 "Viscous damping (0 = off)";
  parameter Real theta0(unit = "rad") = 0 "Neutral (unloaded) ankle angle of the spring, dorsiflexion + (0 = the paper's law)";
  parameter Real hyst(unit = "1", min = 0, max = 0.9) = 0 "Foam hysteresis: loading x(1+hyst), unloading x(1-hyst); return (1-hyst)/(1+hyst) per cycle (0 = off, the plain Eq. 6; a foam SACH: 0.25-0.54, e.g. 0.35)";
  parameter Real uwRef(unit = "rad2/s", min = 1e-4) = 0.05 "Width of the smooth loading/unloading switch in u*omega";
  Real u(unit = "rad") "Spring deflection from the neutral angle, theta - theta0";
  Real Ka(unit = "N.m/rad") "Secant stiffness Ka(u)";
  Real kel(unit = "N.m/rad") "Tangent stiffness of the elastic part, d(Ka u)/du";
  Real tauEl(unit = "N.m") "Elastic torque -Ka u";
  Real dir(unit = "1") "Loading (+1) / unloading (-1) indicator, tanh(u omega/uwRef)";
equation
  u = theta - theta0;
  Ka = acoef * u * u + bcoef * u + ccoef;
  kel = 3 * acoef * u * u + 2 * bcoef * u + ccoef;
  tauEl = -Ka * u;
  dir = tanh(u * omega / uwRef);
  tau0 = tauEl * (1 + hyst * dir) - d * omega;
  k = kel * (1 + hyst * dir) - tauEl * hyst * (1 - dir * dir) * omega / uwRef;
  b = d - tauEl * hyst * (1 - dir * dir) * u / uwRef;
  annotation(experiment(StopTime = 1.0));
end SACHSpring;
