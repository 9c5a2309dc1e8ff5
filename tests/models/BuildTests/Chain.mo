within BuildTests;
model Chain "Planar 3-link chain on a fixed pivot with point masses, joint torques and tip-ground contact"
  constant Integer n = 3 "number of links";
  parameter Real g(unit = "m/s2") = 9.81 "gravitational acceleration";
  parameter Real m[n](each unit = "kg") = {1.0, 0.8, 0.5} "point mass at the end of each link";
  parameter Real l[n](each unit = "m") = {0.5, 0.4, 0.3} "link lengths";
  parameter Real h0(unit = "m") = 1.0 "pivot height above the ground";
  parameter Real d(unit = "N.m.s/rad") = 0.05 "joint damping";
  parameter Real kc(unit = "N/m") = 1e4 "contact stiffness";
  parameter Real cc(unit = "N.s/m") = 50 "contact damping";
  parameter Real muc = 0.5 "friction coefficient";
  parameter Real vs(unit = "m/s") = 0.05 "friction regularisation velocity";
  input Real tau[n](each unit = "N.m", each start = 0) "joint torques (joint i between link i-1 and link i)";
  output Real tip[2](each unit = "m") "tip position x, y";
  output Real Fc[2](each unit = "N") "contact force on the tip x, y";
  Real phi[n](each unit = "rad", start = {0.8, 0.6, 0.4}, each fixed = true) "absolute link angles from the downward vertical";
  Real w[n](each unit = "rad/s", each start = 0, each fixed = true) "absolute angular velocities";
  Real M[n, n] "mass matrix";
  Real rhs[n] "generalised forces minus Coriolis/centrifugal terms";
  Real mu[n](each unit = "kg") "mass outboard of (and including) link i";
  Real tauj[n](each unit = "N.m") "joint torques including damping";
  Real Q[n](each unit = "N.m") "generalised forces of the joint torques";
  Real vtip[2](each unit = "m/s") "tip velocity";
protected
  parameter Real Tl[n, n] = {{1, 0, 0}, {1, 1, 0}, {1, 1, 1}} "lower-triangular ones";
equation
  mu[n] = m[n];
  for i in 1:n - 1 loop
    mu[i] = mu[i + 1] + m[i];
  end for;
  for i in 1:n loop
    M[i, :] = (transpose(Tl)*(Tl[:, i] .* m)) .* (l[i]*l) .* cos(phi[i] .- phi);
  end for;
  tip[1] = sum(l .* sin(phi));
  tip[2] = h0 - sum(l .* cos(phi));
  vtip[1] = sum(l .* cos(phi) .* w);
  vtip[2] = sum(l .* sin(phi) .* w);
  Fc[2] = contactForce(tip[2], vtip[2], kc, cc);
  Fc[1] = -muc*Fc[2]*tanh(vtip[1]/vs);
  tauj[1] = tau[1] - d*w[1];
  for i in 2:n loop
    tauj[i] = tau[i] - d*(w[i] - w[i - 1]);
  end for;
  Q[n] = tauj[n];
  for i in 1:n - 1 loop
    Q[i] = tauj[i] - tauj[i + 1];
  end for;
  for i in 1:n loop
    rhs[i] = Q[i] - g*mu[i]*l[i]*sin(phi[i])
             - l[i]*sum((transpose(Tl)*(Tl[:, i] .* m)) .* l .* sin(phi[i] .- phi) .* w .* w)
             + Fc[1]*l[i]*cos(phi[i]) + Fc[2]*l[i]*sin(phi[i]);
  end for;
  der(phi) = w;
  M*der(w) = rhs;
  annotation(experiment(StopTime = 2.0));
end Chain;
