within ProstheticRunning.Residual;
model ResidualUnit "Pelvis residual (assist) actuators: PD on hip forward velocity, hip height and HAT angle toward the reference"
  // res0 = {kx*(xRef - x) + bx*(xdRef - xd), ky*(yRef - y) + by*(ydRef - yd), kphi*(phiRef - phi) + bphi*(phidRef - phid)},
  // kres = {kx, ky, kphi}, bres = {bx, by, bphi}. xdRef = vRef + oscillation (va, vb), yRef, phiRef: Fourier series in
  // psi = omega*time + phase; xRef is the integral of xdRef.
  // All gains zero = off. Default reference: 3.0 m/s, hip height 0.90 m with a 2-cm step-frequency oscillation
  // (assumption: lowest near mid-stance), trunk lean from Hamner & Delp (2013) (docs/models.md).
  parameter Real vRef(unit = "m/s", min = 0) = 3.0 "Reference forward speed (mean over a cycle)";
  parameter Real va[6](each unit = "m/s") = zeros(6) "Forward velocity oscillation cosine coefficients per harmonic (0 = constant speed)";
  parameter Real vb[6](each unit = "m/s") = zeros(6) "Forward velocity oscillation sine coefficients per harmonic";
  parameter Real y0(unit = "m") = 0.90 "Reference hip height, mean";
  parameter Real ya[6](each unit = "m") = {0, 0.0162, 0, 0, 0, 0} "Hip height cosine coefficients per harmonic";
  parameter Real yb[6](each unit = "m") = {0, -0.0118, 0, 0, 0, 0} "Hip height sine coefficients per harmonic";
  parameter Real phi0(unit = "rad") = -0.20735 "Reference HAT angle, mean (forward lean negative)";
  parameter Real phia[6](each unit = "rad") = {0.00174, 0.02892, 0.00060, -0.00182, 0.00011, -0.00110} "HAT angle cosine coefficients";
  parameter Real phib[6](each unit = "rad") = {-0.00131, -0.02103, -0.00042, 0.00295, 0.00002, -0.00002} "HAT angle sine coefficients";
  parameter Real omega(unit = "rad/s", min = 0) = 8.7754 "Gait cycle angular frequency";
  parameter Real phase(unit = "rad") = 0 "Reference phase at time 0";
  parameter Real kx(unit = "N/m", min = 0) = 0 "Forward position gain (reference x = vRef*time; 0 by default)";
  parameter Real bx(unit = "N.s/m", min = 0) = 1000 "Forward velocity gain";
  parameter Real ky(unit = "N/m", min = 0) = 20000 "Hip height gain";
  parameter Real by(unit = "N.s/m", min = 0) = 1000 "Hip vertical velocity gain";
  parameter Real kphi(unit = "N.m/rad", min = 0) = 2000 "HAT angle gain";
  parameter Real bphi(unit = "N.m.s/rad", min = 0) = 200 "HAT angular velocity gain";
  input Real q[9](each start = 0) "Body generalised coordinates [m, m, rad x7]";
  input Real qd[9](each start = 0) "Body generalised velocities [m/s, m/s, rad/s x7]";
  output Real res0[3] "Residual channel at the communication point: x force [N], y force [N], HAT moment [N.m]";
  output Real kres[3] "Residual stiffness [N/m, N/m, N.m/rad]";
  output Real bres[3] "Residual damping [N.s/m, N.s/m, N.m.s/rad]";
  output Real yRef(unit = "m") "Reference hip height";
  output Real phiRef(unit = "rad") "Reference HAT angle";
  Real psi(unit = "rad") "Gait phase";
  Real cosn[6](each unit = "1") "cos(n psi)";
  Real sinn[6](each unit = "1") "sin(n psi)";
  Real ydRef(unit = "m/s") "Reference hip vertical velocity";
  Real xdRef(unit = "m/s") "Reference hip forward velocity";
  Real xRef(unit = "m") "Reference hip forward position (integral of xdRef, 0 at time 0 for constant speed)";
  Real phidRef(unit = "rad/s") "Reference HAT angular velocity";
protected
  constant Real nh[6] = {1, 2, 3, 4, 5, 6} "Harmonic numbers";
equation
  psi = omega * time + phase;
  cosn = cos(nh * psi);
  sinn = sin(nh * psi);
  yRef = y0 + sum(ya .* cosn + yb .* sinn);
  ydRef = omega * sum(nh .* (yb .* cosn - ya .* sinn));
  phiRef = phi0 + sum(phia .* cosn + phib .* sinn);
  phidRef = omega * sum(nh .* (phib .* cosn - phia .* sinn));
  xdRef = vRef + sum(va .* cosn + vb .* sinn);
  xRef = vRef * time + sum((va .* sinn - vb .* cosn) ./ (omega * nh));
  res0[1] = kx * (xRef - q[1]) + bx * (xdRef - qd[1]);
  res0[2] = ky * (yRef - q[2]) + by * (ydRef - qd[2]);
  res0[3] = kphi * (phiRef - q[3]) + bphi * (phidRef - qd[3]);
  kres[1] = kx;
  kres[2] = ky;
  kres[3] = kphi;
  bres[1] = bx;
  bres[2] = by;
  bres[3] = bphi;
  annotation(experiment(StopTime = 1.0));
end ResidualUnit;
