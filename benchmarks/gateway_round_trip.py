"""What hardware in the loop costs per step: a UdpGateway model stepping a `flexfmu device sensor`
over loopback UDP (two round trips per step: OUTPUTS and STEP), against the Sensor model stepped
directly in the same loop. Prints microseconds per step and the ratio.

    python benchmarks/gateway_round_trip.py
"""

from __future__ import annotations

from _timing import best_wall

from flexfmu.gateway.device import free_port, spawn, stop
from flexfmu.models import Sensor, UdpGateway

STEPS, H = 5000, 0.002


def loop(model, input_name: str) -> None:
    t = 0.0
    for k in range(STEPS):
        setattr(model, input_name, k * 1e-3)
        model.update_outputs(t)
        model.step(t, H)
        t += H


def main() -> None:
    port = free_port()
    device = spawn("sensor", port)
    try:
        gateway = UdpGateway()
        gateway.device_port = port
        # each repetition starts a new session at t = 0 (the device refuses a step that goes back in time)
        through_udp = best_wall(lambda: (gateway.initialize(0.0), loop(gateway, "u_1")), 3) / STEPS
        lost = gateway.lost
    finally:
        stop(device)
    sensor = Sensor()
    sensor.initialize(0.0)
    direct = best_wall(lambda: loop(sensor, "true_value"), 3) / STEPS
    print(f"gateway + device over loopback UDP: {through_udp * 1e6:7.1f} us per step (lost {lost})")
    print(f"Sensor model stepped directly:       {direct * 1e6:7.1f} us per step")
    print(f"ratio {through_udp / direct:.0f}x; per round trip {through_udp / 2 * 1e6:.1f} us")


if __name__ == "__main__":
    main()
