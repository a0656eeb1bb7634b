"""The cockpit's panes, one module each, every one built under its tab and drawn from `Now`
(`groundstation.service.ui.cockpit`). Fly: commands, flight, battery, altitude, duty cycle, thermal,
faults, link, inject; Plan: mission; Logs: logs, replay; Vehicle: parameters, station."""
