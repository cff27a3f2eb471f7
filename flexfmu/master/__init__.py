"""The co-simulation master: SSP system descriptions, a multi-rate fixed-step algorithm in the
libcosim style, observers that record and manipulators that apply scenarios."""
