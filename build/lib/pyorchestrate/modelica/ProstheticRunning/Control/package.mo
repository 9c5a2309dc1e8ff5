within ProstheticRunning;
package Control "Joint controllers"
end Control;
