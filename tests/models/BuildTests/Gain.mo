within BuildTests;
block Gain "Stateless unit with direct feedthrough: y = -k u (a P controller for the pendulum)"
  parameter Real k(unit = "N.m/rad") = 5.0 "gain";
  input Real u(unit = "rad", start = 0) "measured angle";
  output Real y(unit = "N.m") "torque";
equation
  y = -k*u;
end Gain;
