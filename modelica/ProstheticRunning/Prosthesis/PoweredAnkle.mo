within ProstheticRunning.Prosthesis;
model PoweredAnkle "Powered ankle, finite-state impedance control (Sup, Bohara & Goldfarb): early stance, late stance with push-off, swing; phase weights smooth in the foot load and ankle angle"
  extends ProstheticRunning.Interfaces.PartialAnkleUnit;
  // Per phase i an impedance tau_i = -k_i (theta - thetaE_i) - b_i omega (dorsiflexion +: the torque pulls the
  // ankle toward thetaE_i; Sup et al. write it tau = k (theta - thetaE) + b omega for the joint moment).
  // Phase weights (sum 1, no events):
  //   stance weight sL = x^2 (3 - 2x), x = clip(load/loadFull, 0, 1) (C1 in the load, as in JointController);
  //   late-stance latch z (state): der(z) = rLatch [sL trig (1 - z) - (1 - sL) z], trig = (1 + tanh((theta -
  //   thetaLS)/wTheta))/2: z rises to 1 once the loaded ankle has dorsiflexed past thetaLS, holds while the
  //   foot is loaded and resets in swing (the unloaded foot), so push-off is not undone when the ankle
  //   plantarflexes back below thetaLS; the latch rate rLatch sets how fast (10 ms at 100 1/s);
  //   wES = sL (1 - z), wLS = sL z, wSW = 1 - sL.
  // Channel: tau0 = sum w_i tau_i, k = sum w_i k_i, b = sum w_i b_i (the weights do not depend on theta,
  // omega at an instant: exact derivatives).
  parameter Real kES(unit = "N.m/rad", min = 0, max = 2000) = 400 "Early-stance stiffness";
  parameter Real thetaES(unit = "rad", min = -0.4, max = 0.3) = -0.087 "Early-stance equilibrium angle";
  parameter Real bES(unit = "N.m.s/rad", min = 0, max = 50) = 3 "Early-stance damping";
  parameter Real kLS(unit = "N.m/rad", min = 0, max = 2000) = 450 "Late-stance (push-off) stiffness";
  parameter Real thetaLSE(unit = "rad", min = -0.6, max = 0.2) = -0.15 "Late-stance equilibrium angle (push-off target, plantarflexed)";
  parameter Real bLS(unit = "N.m.s/rad", min = 0, max = 50) = 2 "Late-stance damping";
  parameter Real kSW(unit = "N.m/rad", min = 0, max = 500) = 40 "Swing stiffness";
  parameter Real thetaSW(unit = "rad", min = -0.4, max = 0.3) = 0 "Swing equilibrium angle (foot clearance)";
  parameter Real bSW(unit = "N.m.s/rad", min = 0, max = 20) = 1 "Swing damping";
  parameter Real loadFull(unit = "N", min = 1, max = 2000) = 100 "Foot load at which the stance weight reaches 1";
  parameter Real thetaLS(unit = "rad", min = -0.2, max = 0.5) = 0.15 "Dorsiflexion that switches early to late stance";
  parameter Real wTheta(unit = "rad", min = 1e-3, max = 0.2) = 0.02 "Width of the angle switch";
  parameter Real rLatch(unit = "1/s", min = 1, max = 1000) = 100 "Rate of the late-stance latch";
  Real x(unit = "1") "Normalised load, clipped to [0, 1]";
  Real sL(unit = "1") "Stance weight";
  Real trig(unit = "1") "Late-stance trigger from the ankle angle";
  Real z(start = 0, fixed = true, unit = "1") "Late-stance latch (state)";
  output Real wES(unit = "1") "Early-stance phase weight";
  output Real wLS(unit = "1") "Late-stance (push-off) phase weight";
  output Real wSW(unit = "1") "Swing phase weight";
equation
  x = min(max(load / loadFull, 0), 1);
  sL = x * x * (3 - 2 * x);
  trig = 0.5 * (1 + tanh((theta - thetaLS) / wTheta));
  der(z) = rLatch * (sL * trig * (1 - z) - (1 - sL) * z);
  wES = sL * (1 - z);
  wLS = sL * z;
  wSW = 1 - sL;
  tau0 = wES * (-kES * (theta - thetaES) - bES * omega) + wLS * (-kLS * (theta - thetaLSE) - bLS * omega) + wSW * (-kSW * (theta - thetaSW) - bSW * omega);
  k = wES * kES + wLS * kLS + wSW * kSW;
  b = wES * bES + wLS * bLS + wSW * bSW;
  annotation(experiment(StopTime = 1.0));
end PoweredAnkle;
