"""The FMUs for other tools: building them, the FMI guard, the SSP, the container FMU, other hosts, `orchestrator info`."""
