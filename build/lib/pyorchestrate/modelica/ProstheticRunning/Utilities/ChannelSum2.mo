within ProstheticRunning.Utilities;
model ChannelSum2 "Sum of two actuator channels acting on the same joint (e.g. SACH spring + lock)"
  input Real tau0_1(start = 0, unit = "N.m") "Channel 1 torque";
  input Real k_1(start = 0, unit = "N.m/rad") "Channel 1 stiffness";
  input Real b_1(start = 0, unit = "N.m.s/rad") "Channel 1 damping";
  input Real tau0_2(start = 0, unit = "N.m") "Channel 2 torque";
  input Real k_2(start = 0, unit = "N.m/rad") "Channel 2 stiffness";
  input Real b_2(start = 0, unit = "N.m.s/rad") "Channel 2 damping";
  output Real tau0(unit = "N.m") "Summed torque";
  output Real k(unit = "N.m/rad") "Summed stiffness";
  output Real b(unit = "N.m.s/rad") "Summed damping";
equation
  tau0 = tau0_1 + tau0_2;
  k = k_1 + k_2;
  b = b_1 + b_2;
  annotation(experiment(StopTime = 1.0));
end ChannelSum2;
