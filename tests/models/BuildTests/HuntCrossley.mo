within BuildTests;
model HuntCrossley "Point mass dropped onto a Hunt-Crossley ground contact, F = k pen^1.5 (1 - d vy)"
  parameter Real g(unit = "m/s2") = 9.81 "gravitational acceleration";
  parameter Real m(unit = "kg") = 1.0 "mass";
  parameter Real k(unit = "N/m1.5") = 1e5 "contact stiffness";
  parameter Real d(unit = "s/m") = 1.0 "contact damping";
  output Real y(unit = "m", start = 0.05, fixed = true) "height above the ground";
  Real v(unit = "m/s", start = 0.0, fixed = true) "vertical velocity";
  Real pen(unit = "m") "penetration, 0 off the ground";
  output Real F(unit = "N") "normal contact force";
equation
  pen = max(0, -y);
  F = max(0, k * pen * sqrt(pen) * (1 - d * v));
  der(y) = v;
  m * der(v) = -m * g + F;
  annotation(experiment(StopTime = 0.3));
end HuntCrossley;
