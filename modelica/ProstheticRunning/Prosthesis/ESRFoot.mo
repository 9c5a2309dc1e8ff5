within ProstheticRunning.Prosthesis;
model ESRFoot "Carbon-fibre energy-storing-and-return foot: soft heel spring in plantarflexion, stiff low-loss keel in dorsiflexion, blended by the ankle angle"
  extends ProstheticRunning.Interfaces.PartialAnkleUnit;
  // u = theta - theta0; keel weight s = (1 + tanh(u/uBlend))/2 (0: heel, plantarflexion; 1: keel, dorsiflexion).
  // Elastic torque tauEl = -Ke(u) u with Ke = (1 - s) kHeel + s kKeel (a function of theta only: conservative).
  // Losses as in SACHSpring: tau = tauEl (1 + h(s) tanh(u omega/uwRef)) - dE(s) omega, with h = (1 - s) hHeel + s hKeel,
  // dE = (1 - s) dHeel + s dKeel. A keel loading cycle returns about (1 - hKeel)/(1 + hKeel) (hKeel = 0.04: 92 %).
  parameter Real kHeel(unit = "N.m/rad", min = 1, max = 3000) = 250 "Heel spring stiffness (plantarflexion)";
  parameter Real kKeel(unit = "N.m/rad", min = 1, max = 5000) = 500 "Keel spring stiffness about the forefoot (dorsiflexion)";
  parameter Real theta0(unit = "rad", min = -0.4, max = 0.2) = -0.087 "Neutral (unloaded) ankle angle, dorsiflexion +";
  parameter Real uBlend(unit = "rad", min = 0.005, max = 0.2) = 0.03 "Width of the heel-keel blend in the ankle angle";
  parameter Real hHeel(unit = "1", min = 0, max = 0.9) = 0.15 "Heel hysteresis (return (1-h)/(1+h))";
  parameter Real hKeel(unit = "1", min = 0, max = 0.5) = 0.04 "Keel hysteresis (return (1-h)/(1+h))";
  parameter Real dHeel(unit = "N.m.s/rad", min = 0, max = 50) = 0.5 "Heel viscous damping";
  parameter Real dKeel(unit = "N.m.s/rad", min = 0, max = 50) = 0.2 "Keel viscous damping";
  parameter Real uwRef(unit = "rad2/s", min = 1e-4) = 0.05 "Width of the smooth loading/unloading switch in u*omega";
  Real u(unit = "rad") "Deflection from the neutral angle";
  Real s(unit = "1") "Keel weight (0 heel, 1 keel)";
  Real ds(unit = "1/rad") "d(s)/d(theta)";
  Real Ke(unit = "N.m/rad") "Blended secant stiffness";
  Real tauEl(unit = "N.m") "Elastic torque -Ke u";
  Real kel(unit = "N.m/rad") "-d(tauEl)/d(theta)";
  Real h(unit = "1") "Blended hysteresis";
  Real dE(unit = "N.m.s/rad") "Blended viscous damping";
  Real dir(unit = "1") "Loading (+1) / unloading (-1) indicator, tanh(u omega/uwRef)";
equation
  u = theta - theta0;
  s = 0.5 * (1 + tanh(u / uBlend));
  ds = 0.5 * (1 - tanh(u / uBlend) ^ 2) / uBlend;
  Ke = (1 - s) * kHeel + s * kKeel;
  tauEl = -Ke * u;
  kel = Ke + (kKeel - kHeel) * ds * u;
  h = (1 - s) * hHeel + s * hKeel;
  dE = (1 - s) * dHeel + s * dKeel;
  dir = tanh(u * omega / uwRef);
  tau0 = tauEl * (1 + h * dir) - dE * omega;
  k = kel * (1 + h * dir) - tauEl * ((hKeel - hHeel) * ds * dir + h * (1 - dir * dir) * omega / uwRef) + (dKeel - dHeel) * ds * omega;
  b = dE - tauEl * h * (1 - dir * dir) * u / uwRef;
  annotation(experiment(StopTime = 1.0));
end ESRFoot;
