within ProstheticRunning.Interfaces;
partial model PartialAnkleUnit "Interface of a one-joint channel unit: joint angle and rate (and the foot load) in, actuator channel out"
  input Real theta(start = 0, unit = "rad") "Joint angle in model convention (ankle: dorsiflexion positive)";
  input Real omega(start = 0, unit = "rad/s") "Joint angular velocity in model convention";
  input Real load(start = 0, unit = "N") "Vertical ground reaction force on the unit's foot (connect from the Body's grfR[2]); passive units ignore it";
  output Real tau0(unit = "N.m") "Channel torque at the communication point (acts on the child segment, CCW positive)";
  output Real k(unit = "N.m/rad") "Channel local stiffness, -d(tau)/d(theta)";
  output Real b(unit = "N.m.s/rad") "Channel local damping, -d(tau)/d(omega)";
end PartialAnkleUnit;
