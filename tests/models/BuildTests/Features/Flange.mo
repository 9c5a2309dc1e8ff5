within BuildTests.Features;
connector Flange "1D translational flange"
  Real s(unit = "m") "position";
  flow Real f(unit = "N") "force into the component";
end Flange;
