"""What hardware in the loop costs per step: a UdpGateway model stepping a `flexfmu device sensor`
over loopback UDP (FXG2, two round trips per step: OUTPUTS and STEP), a DcpGateway model stepping
`flexfmu device sensor --protocol dcp` in NRT (DCP 1.0: DAT_input_output, STC_do_step,
STC_send_outputs and their acknowledgements, notifications and outputs), against the Sensor model
stepped directly in the same loop. Then DCP in SRT: the slave on its own 2 ms clock, the arrival
times of its outputs at a master in this process, their jitter against the step. Prints
microseconds per step and the ratios.

    python benchmarks/gateway_round_trip.py
"""

from __future__ import annotations

import statistics
import subprocess
import tempfile
import time
from pathlib import Path

from _timing import best_wall

from flexfmu.dcp import description
from flexfmu.dcp.constants import OpMode
from flexfmu.dcp.master import DcpMaster
from flexfmu.gateway.device import free_port, spawn, stop
from flexfmu.models import DcpGateway, Sensor, UdpGateway

STEPS, H = 5000, 0.002


def loop(model, input_name: str) -> None:
    t = 0.0
    for k in range(STEPS):
        setattr(model, input_name, k * 1e-3)
        model.update_outputs(t)
        model.step(t, H)
        t += H


def dcp_slave(folder: Path) -> tuple[subprocess.Popen, Path]:
    """`flexfmu device sensor --protocol dcp` in the benchmark's time resolution, and its .dcpx."""
    dcpx = folder / "Sensor.dcpx"
    options = ("--protocol", "dcp", "--resolution", str(H), "--dcpx", str(dcpx))
    return spawn("sensor", free_port(), "127.0.0.1", *options), dcpx


def through_dcp_nrt(dcpx: Path) -> float:
    gateway = DcpGateway()
    gateway.slave_description, gateway.input_signals, gateway.output_signals = str(dcpx), "true_value", "measured_value"

    def run() -> None:
        gateway.initialize(0.0)  # a new registration each repetition
        loop(gateway, "u_1")
        gateway.terminate()

    return best_wall(run, 3) / STEPS


def srt_arrivals(dcpx: Path, seconds: float = 2.0) -> list[float]:
    desc = description.read(dcpx)
    master = DcpMaster(desc, [desc.named("true_value")], [desc.named("measured_value")], op_mode=OpMode.SRT)
    master.start([0.0])
    master.run()
    arrivals, end = [], time.monotonic() + seconds
    while time.monotonic() < end:
        if master.latest(wait=0.05) is not None:
            arrivals.append(time.monotonic())
    master.stop()
    master.close()
    return arrivals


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
    with tempfile.TemporaryDirectory() as folder:
        slave, dcpx = dcp_slave(Path(folder))
        try:
            nrt = through_dcp_nrt(dcpx)
            arrivals = srt_arrivals(dcpx)
        finally:
            slave.terminate()
            log = slave.communicate(timeout=10)[1]
    sensor = Sensor()
    sensor.initialize(0.0)
    direct = best_wall(lambda: loop(sensor, "true_value"), 3) / STEPS
    print(f"UdpGateway + device over loopback UDP (FXG2): {through_udp * 1e6:7.1f} us per step (lost {lost})")
    print(
        f"DcpGateway + DCP slave, NRT, loopback:        {nrt * 1e6:7.1f} us per step ({nrt / through_udp:.2f} x FXG2's)"
    )
    print(f"Sensor model stepped directly:                {direct * 1e6:7.1f} us per step")
    print(
        f"FXG2 {through_udp / direct:.0f}x, DCP NRT {nrt / direct:.0f}x the model; a {H * 1e3:g} ms step leaves "
        f"{(H - nrt) * 1e6:.0f} us of it for the rest of the system under DCP NRT"
    )
    gaps = [b - a for a, b in zip(arrivals, arrivals[1:])]
    late = [line for line in log.splitlines() if "SRT" not in line and "late" in line]
    print(
        f"DCP SRT, {H * 1e3:g} ms steps on the slave's clock, {len(arrivals)} outputs received in 2 s: "
        f"gap mean {statistics.mean(gaps) * 1e6:.0f} us, std {statistics.stdev(gaps) * 1e6:.0f} us, "
        f"max {max(gaps) * 1e6:.0f} us; the slave: {late[-1].split('] ')[-1] if late else '?'}"
    )


if __name__ == "__main__":
    main()
