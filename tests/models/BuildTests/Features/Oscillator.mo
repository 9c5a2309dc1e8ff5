within BuildTests.Features;
model Oscillator "Components, modifiers and connect(): mass on a spring, s(t) = cos(sqrt(c/m) t)"
  Mass mass(m = 2.0) "the mass";
  Spring spring(c = 8.0) "the spring";
  output Real s(unit = "m") "mass position";
equation
  connect(mass.a, spring.a);
  s = mass.s;
end Oscillator;
