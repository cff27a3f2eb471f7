"""Hardware in the loop: the UDP datagram protocol, the UdpGateway model that speaks it (wrapped as
an FMU by fmus/udp_gateway.py) and a device server for flexfmu's models."""
