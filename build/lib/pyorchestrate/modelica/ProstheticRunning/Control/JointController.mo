within ProstheticRunning.Control;
model JointController "PD tracking of order-6 Fourier joint references (Eq. 3), impedance-form channels, per-joint enable"
  // Reference per joint j: thetaRef = a0[j] + sum_n (a[j,n] cos(n psi) + bcoef[j,n] sin(n psi)), psi = omegaGait*time + phase.
  // Channel: tau0 = enable*(K*(thetaRef - theta) + C*(omegaRef - omega) + tauFF), k = enable*K, b = enable*C.
  // The left-leg coefficients are supplied already shifted by half a cycle. Defaults: Hamner & Delp (2013) 3.0 m/s
  // mean running kinematics (stride 0.716 s) fitted to order 6 (docs/models.md); joint 3 (right ankle) is enabled,
  // set enable[3] = 0 to leave it to a prosthesis.
  parameter Real K[6](each unit = "N.m/rad") = {1500, 1500, 800, 1500, 1500, 800} "Proportional gains (hipR, kneeR, ankleR, hipL, kneeL, ankleL)";
  parameter Real C[6](each unit = "N.m.s/rad") = {60, 60, 30, 60, 60, 30} "Derivative gains";
  parameter Real enable[6](each unit = "1") = {1, 1, 1, 1, 1, 1} "Per-joint enable (1 = tracked, 0 = channel off)";
  parameter Real omegaGait(unit = "rad/s") = 8.7754 "Gait cycle angular frequency 2 pi / stride time";
  parameter Real phase(unit = "rad") = 0 "Reference phase at time 0";
  parameter Real a0[6](each unit = "rad") = {0.39825, -0.85952, 0.01215, 0.39825, -0.85952, 0.01215} "Fourier mean per joint";
  parameter Real a[6, 6](each unit = "rad") = {{0.35319, -0.14925, -0.04298, -0.00190, -0.00494, 0.00261}, {0.25095, 0.29026, 0.07957, 0.01854, 0.00863, -0.00220}, {0.18983, -0.17305, -0.04760, 0.02134, -0.00541, 0.00235}, {-0.35319, -0.14925, 0.04298, -0.00190, 0.00494, 0.00261}, {-0.25095, 0.29026, -0.07957, 0.01854, -0.00863, -0.00220}, {-0.18983, -0.17305, 0.04760, 0.02134, 0.00541, 0.00235}} "Fourier cosine coefficients a[joint, harmonic]";
  parameter Real bcoef[6, 6](each unit = "rad") = {{-0.25592, 0.11851, 0.02467, -0.00612, -0.00135, -0.00206}, {0.52027, -0.34433, -0.02519, -0.00946, -0.00592, 0.00613}, {0.08971, 0.09874, -0.06651, -0.00955, 0.00064, -0.01341}, {0.25592, 0.11851, -0.02467, -0.00612, 0.00135, -0.00206}, {-0.52027, -0.34433, 0.02519, -0.00946, 0.00592, 0.00613}, {-0.08971, 0.09874, 0.06651, -0.00955, -0.00064, -0.01341}} "Fourier sine coefficients bcoef[joint, harmonic]";
  parameter Real ff0[6](each unit = "N.m") = zeros(6) "Feed-forward torque mean per joint";
  parameter Real ffa[6, 6](each unit = "N.m") = zeros(6, 6) "Feed-forward torque cosine coefficients [joint, harmonic]";
  parameter Real ffb[6, 6](each unit = "N.m") = zeros(6, 6) "Feed-forward torque sine coefficients [joint, harmonic]";
  input Real theta[6](each start = 0, each unit = "rad") "Joint angles, model convention";
  input Real omega[6](each start = 0, each unit = "rad/s") "Joint angular velocities, model convention";
  output Real tau0[6](each unit = "N.m") "Channel torque at the communication point";
  output Real k[6](each unit = "N.m/rad") "Channel stiffness";
  output Real b[6](each unit = "N.m.s/rad") "Channel damping";
  output Real thetaRef[6](each unit = "rad") "Reference joint angles";
  output Real omegaRef[6](each unit = "rad/s") "Reference joint angular velocities";
  Real psi(unit = "rad") "Gait phase";
  Real cosn[6](each unit = "1") "cos(n psi), n = 1..6";
  Real sinn[6](each unit = "1") "sin(n psi), n = 1..6";
  Real tauFF[6](each unit = "N.m") "Feed-forward torque";
protected
  constant Real nh[6] = {1, 2, 3, 4, 5, 6} "Harmonic numbers";
equation
  psi = omegaGait * time + phase;
  cosn = cos(nh * psi);
  sinn = sin(nh * psi);
  for j in 1:6 loop
    thetaRef[j] = a0[j] + sum(a[j, :] .* cosn + bcoef[j, :] .* sinn);
    omegaRef[j] = omegaGait * sum(nh .* (bcoef[j, :] .* cosn - a[j, :] .* sinn));
    tauFF[j] = ff0[j] + sum(ffa[j, :] .* cosn + ffb[j, :] .* sinn);
  end for;
  tau0 = enable .* (K .* (thetaRef - theta) + C .* (omegaRef - omega) + tauFF);
  k = enable .* K;
  b = enable .* C;
  annotation(experiment(StopTime = 1.0));
end JointController;
