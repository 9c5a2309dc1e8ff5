within ProstheticRunning.Prosthesis;
model LockUnit "Range stop of the prosthetic ankle (Eq. 5): zero inside [thetaPlantar, thetaDorsi], quadratic beyond"
  extends ProstheticRunning.Interfaces.PartialAnkleUnit;
  // tau = -E (theta - thetaDorsi)^2 for theta > thetaDorsi, +E (theta - thetaPlantar)^2 for theta < thetaPlantar,
  // 0 inside; it opposes further rotation in both directions and is continuous (with its slope) at both limits.
  // k = -d(tau)/d(theta) = 2 E (theta - thetaDorsi) beyond dorsi, 2 E (thetaPlantar - theta) beyond plantar.
  parameter Real E(unit = "N.m/rad2", min = 0) = 2e4 "Stop coefficient";
  parameter Real thetaDorsi(unit = "rad") = 0.2618 "Dorsiflexion limit (15 deg)";
  parameter Real thetaPlantar(unit = "rad") = -0.3491 "Plantarflexion limit (-20 deg)";
  Real over(unit = "rad") "Angle beyond the dorsiflexion limit (0 inside)";
  Real under(unit = "rad") "Angle beyond the plantarflexion limit (0 inside)";
equation
  over = max(theta - thetaDorsi, 0);
  under = max(thetaPlantar - theta, 0);
  tau0 = -E * over * over + E * under * under;
  k = 2 * E * (over + under);
  b = 0;
  annotation(experiment(StopTime = 1.0));
end LockUnit;
