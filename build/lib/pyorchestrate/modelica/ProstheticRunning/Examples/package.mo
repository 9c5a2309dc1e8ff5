within ProstheticRunning;
package Examples "Small runnable examples"
end Examples;
