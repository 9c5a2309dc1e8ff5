within ProstheticRunning;
package Systems "Monolithic models that instantiate the units"
end Systems;
