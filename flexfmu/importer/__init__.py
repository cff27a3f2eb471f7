"""What both the SSP reader (flexfmu/ssp) and the master (flexfmu/master) are built on, and neither
owns: an FMU's interface read from its model description (fmu_info), the neutral description of a
system (system: components, connections, events, values), its direct-feedthrough order (graph),
and bad input (errors). It imports neither of them."""
