within ProstheticRunning;
package Interfaces "Actuator-channel convention and partial units"
  annotation(Documentation(info = "<html>
<p><b>Actuator channel.</b> A channel is three real signals (tau0, k, b): the generalised force at the
communication point [N.m or N], its local stiffness k = -d(tau)/d(theta) [N.m/rad or N/m] and its local damping
b = -d(tau)/d(theta_dot) [N.m.s/rad or N.s/m]. The Body applies, within a communication step,
tau(t) = tau0 - k*(theta(t) - theta0) - b*(theta_dot(t) - theta_dot0), theta0 and theta_dot0 being its own
coordinates latched at the step start (inputs q0, qd0 connected from outputs q, qd). A pure torque source
sets k = b = 0. In a monolithic model q0 = q and qd0 = qd, so the channel reduces to tau = tau0.</p>
<p>A unit that produces a channel for a single joint extends PartialAnkleUnit (inputs theta, omega; outputs
tau0, k, b), which is the swappable interface of the prosthetic ankle units.</p>
</html>"));
end Interfaces;
