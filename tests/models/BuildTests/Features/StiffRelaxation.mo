within BuildTests.Features;
model StiffRelaxation "A fast damped state relaxing (rate lambda) onto a slow forcing, feeding a slow state"
  parameter Real lambda(unit = "1/s") = -1e5 "fast eigenvalue";
  parameter Real w(unit = "rad/s") = 2.0 "forcing frequency";
  input Real u(start = 0.0) "extra forcing of the fast state";
  output Real x(start = 1.0, fixed = true) "fast state: x = cos(w t) when u = 0";
  output Real z(start = 0.0, fixed = true) "slow state: der(z) = x - z";
equation
  der(x) = lambda*(x - cos(w*time)) - w*sin(w*time) + u;
  der(z) = x - z;
end StiffRelaxation;
