within BuildTests.Features;
model MassMatrix "A mass matrix assigned row by row, solved by the converter: M*der(v) = -K*q"
  parameter Real kk(unit = "N/m") = 4.0 "coupling stiffness";
  output Real q[2](start = {1.0, 0.0}, each fixed = true) "positions";
  Real v[2](each start = 0, each fixed = true) "velocities";
  Real M[2, 2] "mass matrix";
  Real f[2] "forces";
equation
  M[1, :] = {2.0, 0.5};
  M[2, :] = {0.5, 1.0};
  f[1] = -kk*q[1] + 1.0*q[2];
  f[2] = 1.0*q[1] - 2.0*q[2];
  der(q) = v;
  M*der(v) = f;
end MassMatrix;
