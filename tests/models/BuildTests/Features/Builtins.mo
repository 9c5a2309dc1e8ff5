within BuildTests.Features;
model Builtins "Builtin functions the patches add or pymoca supports, as algebraic outputs of time"
  output Real yatan2 "atan2(sin t, cos t) = t for t < pi";
  output Real yasin "asin(sin(t/2)) = t/2";
  output Real yacos "acos(cos(t/2)) = t/2";
  output Real yatan "atan(tan(t/4)) = t/4";
  output Real ysmooth "smooth(0, ...) and noEvent(...) pass the expression through";
  output Real ymisc "sqrt, exp, tanh, abs, sign, min, max";
  Real x(start = 0, fixed = true) "dummy state";
equation
  der(x) = 1;
  yatan2 = atan2(sin(time), cos(time));
  yasin = asin(sin(time/2));
  yacos = acos(cos(time/2));
  yatan = atan(tan(time/4));
  ysmooth = smooth(0, noEvent(if time > 0.5 then time else 0.5));
  ymisc = sqrt(4.0) + exp(0.0) + tanh(0.0) + abs(-2.0) + sign(-3.0) + min(1.0, 2.0) + max(1.0, 2.0);
end Builtins;
