within BuildTests;
function contactForce "Penalty normal force of a point on the ground (if-statement in a function)"
  input Real y(unit = "m") "height of the point (y < 0: penetration)";
  input Real vy(unit = "m/s") "vertical velocity of the point";
  input Real k(unit = "N/m") "contact stiffness";
  input Real c(unit = "N.s/m") "contact damping";
  output Real F(unit = "N") "normal force, >= 0";
algorithm
  if y < 0 then
    F := max(0, -k*y - c*vy);
  else
    F := 0;
  end if;
end contactForce;
