within ProstheticRunning;
package Residual "Pelvis residual (assist) actuators"
end Residual;
