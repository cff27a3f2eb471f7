"""The co-simulation master: runs a loaded system description (flexfmu.importer.system) with a
multi-rate fixed-step algorithm in the libcosim style over Simulators, observers that record and
manipulators that apply scenarios."""
