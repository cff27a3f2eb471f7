"""Hardware in the loop: the UDP datagram protocol and a device server for flexfmu's models."""
