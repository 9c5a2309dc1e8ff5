within ProstheticRunning;
package Body "The 9-DOF running body"
end Body;
