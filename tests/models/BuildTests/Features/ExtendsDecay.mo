within BuildTests.Features;
model ExtendsDecay "extends with a modifier: x(t) = exp(-3 t)"
  extends PartialDecay(k = 3.0);
equation
  der(x) = -k*x;
end ExtendsDecay;
