within BuildTests;
model Pendulum "Damped pendulum driven by an input torque"
  parameter Real g(unit = "m/s2") = 9.81 "gravitational acceleration";
  parameter Real m(unit = "kg") = 1.0 "bob mass";
  parameter Real L(unit = "m") = 1.0 "rod length";
  parameter Real d(unit = "N.m.s/rad") = 0.1 "viscous damping";
  input Real tau(unit = "N.m", start = 0.0) "torque about the pivot";
  output Real phi(unit = "rad", start = 0.5, fixed = true) "angle from the downward vertical";
  Real w(unit = "rad/s", start = 0.0, fixed = true) "angular velocity";
  output Real xtip(unit = "m") "horizontal bob position";
equation
  der(phi) = w;
  m*L^2*der(w) = -m*g*L*sin(phi) - d*w + tau;
  xtip = L*sin(phi);
  annotation(experiment(StopTime = 2.0));
end Pendulum;
