"""Turn the FMU definitions in fmus/ into self-contained, standard-clean FMI 2.0 FMUs."""
