within ProstheticRunning;
package Utilities "Channel utilities"
end Utilities;
