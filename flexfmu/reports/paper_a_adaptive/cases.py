"""The experiments of the report: the pendulums, the systems' scenario times, the recorded outputs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from ... import project
from ..paper_a_lqg import OFF_MODEL_ARMS

SYSTEMS = project.SYSTEMS / "paper_a"
FREQUENCIES = (1.5, 1.75, 2.0, 2.25, 2.5)
RELEASE = 2.2
STOP = 15.0  # s: long enough for the swap's transient to settle (systems/paper_a/adaptive_drop.ssd)
AFTER_SWAP = 3.0  # s: paper A, Fig. 16, "three seconds later [after the swap] ... within two millimeters"
# plants whose arm is off the design model: paper-a-lqg's arms, as the PendulumArm's parameters
OFF_MODEL = {name: {f"arm.{prop}_factor": f for prop, f in arm.items()} for name, arm in OFF_MODEL_ARMS.items()}
OFF_MODEL_HZ = (1.5, 2.0, 2.5)
BETWEEN_HZ = (1.625, 1.875, 2.125, 2.375)  # pendulums between FREQUENCIES (and between the bank's designs)
EXAMPLE_HZ = 2.0  # the drop Figs 15 and 16 show


@dataclass(frozen=True)
class Pendulums:
    """The pendulum frequencies (Hz) the report runs: the tables' (`frequencies`), those between them
    (`between`), those of the plants off the design model (`off_model`), and the drop the figures show."""

    frequencies: tuple[float, ...] = FREQUENCIES
    between: tuple[float, ...] = BETWEEN_HZ
    off_model: tuple[float, ...] = OFF_MODEL_HZ
    example: float = EXAMPLE_HZ

    @classmethod
    def chosen(cls, frequencies: Sequence[float]) -> Pendulums:
        """Some of FREQUENCIES, with the BETWEEN_HZ inside their span and the OFF_MODEL_HZ among them
        (else the chosen one nearest EXAMPLE_HZ); ValueError names what is not one of FREQUENCIES."""
        unknown = [f for f in frequencies if f not in FREQUENCIES]
        if unknown or not frequencies:
            raise ValueError(
                f"pendulum frequencies {', '.join(f'{f:g}' for f in unknown) or '(none)'}: "
                f"give some of {', '.join(f'{f:g}' for f in FREQUENCIES)} Hz"
            )
        picked = tuple(sorted(set(frequencies)))
        nearest = min(picked, key=lambda f: abs(f - EXAMPLE_HZ))
        return cls(
            picked,
            tuple(f for f in BETWEEN_HZ if picked[0] < f < picked[-1]),
            tuple(f for f in OFF_MODEL_HZ if f in picked) or (nearest,),
            nearest,
        )

    def all_of_them(self) -> str:
        """The pendulums the targets are measured over, in words."""
        if len(self.frequencies) == 1:
            return "the one pendulum of the tables below"
        return (
            f"the {len(self.frequencies) + len(self.between)} pendulums from {self.frequencies[0]:g} to "
            f"{self.frequencies[-1]:g} Hz (the {len(self.frequencies)} of the tables below and the "
            f"{len(self.between)} between them)"
        )


# systems/paper_a/adaptive_length_change.ssd: 2.0 Hz dropped at 2.2 s, caught at 9 s, 1.6 Hz dropped at 10 s
CATCH, SECOND_DROP, SECOND_HZ = 9.0, 10.0, 1.6


# systems/paper_a/adaptive_relock.ssd: 2.0 Hz dropped at 2.2 s, caught at 9 s (the supervisor told), let go at 12 s
LET_GO, RELOCK_HZ = 12.0, 2.0
RELOCK_STOP = 20.0  # s, the relock and length-change systems' stop time


def scenario_of(system: str, *arm: str) -> dict[str, Any]:
    """The scenario table (and the `arm` parameters) that systems/paper_a/`system` binds: to run
    another system (the filter bank's) through the same experiment, the values read from the file."""
    from ...api import build_and_load

    components = build_and_load(SYSTEMS / system).components
    return {
        "scenario.table": components["scenario"].parameters["table"],
        **{f"arm.{name}": components["arm"].parameters[name] for name in arm},
    }


OUTPUTS = (
    "arm.pendulum_angle",
    "arm.payload_position",
    "supervisor.adapted",
    "supervisor.pendulum_length_estimate",
    "supervisor.adaptations",
    "esprit.detected",
    "esprit.critical_frequency",
) + tuple(f"esprit.singular_value_{i}" for i in range(1, 7))


def hz_of(length: float) -> float:
    return math.sqrt(9.81 / length) / (2 * math.pi) if length > 0 else math.nan


SENSORS = ("vision_position", "vision_orientation", "hub_rate_sensor")
NOISE_FREE = {f"{sensor}.noise_std": 0.0 for sensor in SENSORS}  # the parameters of a run without sensor noise


IMPULSE, IMPULSE_HZ = 7.0, 2.0  # adaptive_disturbance.ssd: the push on the pad with the 2.0 Hz pendulum free


FILTER_BANK_OUTPUTS = (
    "arm.pendulum_angle",
    "arm.payload_position",
    "supervisor.adapted",
    "supervisor.pendulum_length_estimate",
    "supervisor.adaptations",
    "supervisor.identifying",
)
# the controller's handover options measured on the filter bank's drops (the default carries the estimate over)
HANDOVERS = {
    "handed over, 0.5 s": {"controller.handover_time": 0.5},
    "handed over, 0.5 s, pendulum feedback ramped over 0.5 s": {
        "controller.handover_time": 0.5,
        "controller.handover_ramp": 0.5,
    },
}
SLEW_RELEASE, SLEW_HZ = 1.0, 2.0  # adaptive_drop_slew.ssd: the 2.0 Hz pendulum let go at 1 s as the slew begins
