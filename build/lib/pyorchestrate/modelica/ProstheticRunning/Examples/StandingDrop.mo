within ProstheticRunning.Examples;
model StandingDrop "Body dropped 1 cm onto flat feet, joints held at the pose by stiff channels; settles standing"
  // Pose: straight legs and trunk inclined 0.07 rad forward about the ankles (COM over the middle of the feet).
  ProstheticRunning.Body.Body body(q(start = {0, 0.9432, -0.07, -0.07, -0.07, 0, -0.07, -0.07, 0})) "Dropped body";
  parameter Real kHold(unit = "N.m/rad") = 1e4 "Joint holding stiffness";
  parameter Real bHold(unit = "N.m.s/rad") = 100 "Joint holding damping";
  output Real grfY(unit = "N") "Total vertical ground reaction force";
  output Real hipHeight(unit = "m") "Hip height";
equation
  body.tau0 = zeros(6);
  body.k = kHold * ones(6);
  body.b = bHold * ones(6);
  body.res0 = zeros(3);
  body.kres = zeros(3);
  body.bres = zeros(3);
  body.q0[1] = 0;
  body.q0[2] = 0;
  body.q0[3] = -0.07;
  body.q0[4] = -0.07;
  body.q0[5] = -0.07;
  body.q0[6] = 0;
  body.q0[7] = -0.07;
  body.q0[8] = -0.07;
  body.q0[9] = 0;
  body.qd0 = zeros(9);
  grfY = body.grfR[2] + body.grfL[2];
  hipHeight = body.q[2];
  annotation(experiment(StopTime = 5.0, Interval = 0.001));
end StandingDrop;
