within ;
package ProstheticRunning "Planar 7-segment running model with a below-knee prosthesis, as swappable FMU units"
  annotation(Documentation(info = "<html>
<p>Sagittal-plane model of human running (9 DOF, 7 segments) and of a right below-knee prosthesis,
split into units that are each exported as one FMI 2.0 co-simulation FMU. Units exchange
<em>actuator channels</em> (tau0, k, b) in impedance form: within a communication step the body applies
tau = tau0 - k*(theta - theta0) - b*(omega - omega0) with theta0, omega0 latched at the step start
(inputs q0, qd0 of the Body, connected from its own outputs q, qd).</p>
<p>Conventions (docs/interfaces.md): x forward, y up, angles counter-clockwise positive seen from the right;
leg segment angles from the downward vertical, HAT angle from the upward vertical (forward lean is negative);
joint order hipR, kneeR, ankleR, hipL, kneeL, ankleL; model-convention joint angle = child - parent angle.</p>
<p>All quantities are SI. The models are written in the subset of Modelica that pymoca 0.12 translates
(single for-loops, row-wise matrices, no component arrays, explicit unit attributes instead of derived types);
they are standard Modelica and also translate with other tools.</p>
</html>"));
end ProstheticRunning;
