within BuildTests;
model SkewMass "Two coupled oscillators whose linear block in der(v) is regular but not symmetric"
  parameter Real k(unit = "N/m") = 4.0 "stiffness";
  parameter Real d(unit = "N.s/m") = 0.1 "damping";
  input Real f(unit = "N", start = 0) "force on the first";
  Real q[2](each unit = "m", start = {0.3, -0.2}, each fixed = true) "positions";
  Real v[2](each unit = "m/s", each start = 0, each fixed = true) "velocities";
  output Real y(unit = "m") "sum of the positions";
equation
  der(q) = v;
  2*der(v[1]) + der(v[2]) = -k*q[1] - d*v[1] + f;
  0.2*der(v[1]) + der(v[2]) = -k*q[2] + sin(q[1]);
  y = q[1] + q[2];
end SkewMass;
