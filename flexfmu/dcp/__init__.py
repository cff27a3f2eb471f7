"""DCP 1.0, the Distributed Co-Simulation Protocol (Modelica Association, 2019), over UDP_IPv4: its
PDUs (pdus.py), slave state machine (states.py), slave description (description.py), a slave
serving a model or an FMU (slave.py, server.py, unit.py) and a master of one slave (master.py)."""
