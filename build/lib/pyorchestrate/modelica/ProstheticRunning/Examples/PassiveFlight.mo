within ProstheticRunning.Examples;
model PassiveFlight "Body thrown into the air with no actuation: total energy and horizontal momentum stay constant"
  ProstheticRunning.Body.Body body(q(start = {0, 3, 0.2, 0.5, -0.3, 0.1, -0.4, -0.8, -0.5}), qd(start = {1, 4.905, 1, -2, 3, -1, 2, -3, 4})) "Body in flight";
  output Real energy(unit = "J") "Total mechanical energy (constant)";
  output Real momentumX(unit = "kg.m/s") "Horizontal momentum (constant)";
equation
  body.tau0 = zeros(6);
  body.k = zeros(6);
  body.b = zeros(6);
  body.res0 = zeros(3);
  body.kres = zeros(3);
  body.bres = zeros(3);
  body.q0 = body.q;
  body.qd0 = body.qd;
  energy = body.energy;
  momentumX = body.momentum[1];
  annotation(experiment(StopTime = 1.0, Interval = 0.001));
end PassiveFlight;
