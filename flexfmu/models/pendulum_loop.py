"""Paper A's closed loop of plain models, without FMI, wired and stepped as systems/paper_a wires them:
the two vision Sensors on 1/300 s ticks (for the exact 30 ms delay), and every fifth tick (1/60 s)
the hub-rate Sensor, the LqgController, the PendulumArm and, if given, the Scenario (signal_1 the
commanded payload position, signal_2 the pendulum release). For the model knowledge computed from
the models themselves (flexfmu/models/swing_calibration.py) and for the benchmark against co-simulation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from .lqg_controller import LqgController
from .pendulum_arm import PendulumArm
from .scenario import Scenario
from .sensor import Sensor

FINE = 1 / 300
TICKS = 5  # fine ticks per control sample


@dataclass
class PendulumLoop:
    arm: PendulumArm
    vision_position: Sensor
    vision_orientation: Sensor
    hub_rate_sensor: Sensor
    controller: LqgController
    scenario: Scenario | None = None

    def initialize(self) -> None:
        """Initialize every model at t = 0, the sensors on the arm's initial outputs."""
        if self.scenario is not None:
            self.scenario.initialize(0.0)
        self.arm.initialize(0.0)
        for sensor, value in self._measured():
            sensor.true_value = value
            sensor.initialize(0.0)
        self.controller.initialize(0.0)

    def _measured(self) -> tuple[tuple[Sensor, float], ...]:
        arm = self.arm
        return (
            (self.vision_position, arm.payload_position),
            (self.vision_orientation, arm.payload_orientation),
            (self.hub_rate_sensor, arm.hub_rate),
        )

    def run(self, stop: float, on_sample: Callable[[float], None] | None = None) -> None:
        """Step to `stop`; `on_sample(t)` after each control sample, with the models at time t."""
        arm, ct, sc, hr = self.arm, self.controller, self.scenario, self.hub_rate_sensor
        vision = ((self.vision_position, "payload_position"), (self.vision_orientation, "payload_orientation"))
        coarse = TICKS * FINE
        for k in range(round(stop / FINE)):
            t = k * FINE
            for sensor, output in vision:
                sensor.true_value = getattr(arm, output)
                sensor.update_outputs(t)
            if k % TICKS == 0:
                hr.true_value = arm.hub_rate
                hr.update_outputs(t)
                ct.payload_position_measured = self.vision_position.measured_value
                ct.payload_orientation_measured = self.vision_orientation.measured_value
                ct.hub_rate_measured = hr.measured_value
                if sc is not None:
                    ct.reference = sc.signal_1
                ct.update_outputs(t)
                arm.hub_torque = ct.hub_torque
                if sc is not None:
                    arm.pendulum_release = sc.signal_2
                    sc.step(t, coarse)
                for model in (hr, ct, arm):
                    model.step(t, coarse)
                if on_sample is not None:
                    on_sample(t + coarse)
            for sensor, _ in vision:
                sensor.step(t, FINE)
