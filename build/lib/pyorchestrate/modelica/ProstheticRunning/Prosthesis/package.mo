within ProstheticRunning;
package Prosthesis "Prosthetic ankle units"
end Prosthesis;
