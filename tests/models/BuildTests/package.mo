within ;
package BuildTests "Small models that exercise the Modelica -> FMU converter (tests only)"
end BuildTests;
