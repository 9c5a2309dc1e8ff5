within BuildTests;
package Features "One model per converter feature, each with a closed-form solution (see tests/test_build_features.py)"
end Features;
