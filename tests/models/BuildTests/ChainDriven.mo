within BuildTests;
model ChainDriven "The 3-link chain driven by a first-order actuator state with velocity feedback (a state outside positions and velocities)"
  Chain chain;
  parameter Real T(unit = "s") = 0.05 "actuator time constant";
  parameter Real kv(unit = "N.m.s/rad") = 2.0 "velocity feedback into the actuator";
  input Real cmd(unit = "N.m", start = 0) "actuator command";
  Real act(unit = "N.m", start = 0.5, fixed = true) "actuator torque (state)";
  output Real tip[2](each unit = "m") "tip position x, y";
  output Real Fc[2](each unit = "N") "contact force on the tip x, y";
equation
  der(act) = (cmd - act - kv*chain.w[1])/T;
  chain.tau[1] = act;
  chain.tau[2] = -0.5*act;
  chain.tau[3] = 0.25*act;
  tip = chain.tip;
  Fc = chain.Fc;
end ChainDriven;
