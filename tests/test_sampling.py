"""Sampled FMUs at any communication step: a step shorter than the sample period changes nothing
until it reaches a sample instant, a longer one runs each sample it spans with the inputs held (and
warns once), and a step equal to the period gives what it always gave."""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmu_driver import INTERESTING, UNDRIVEN, instance, real_inputs, real_outputs

from flexfmu.packaging import builder
from flexfmu.sampling import SampleClock

PROJECT = Path(__file__).parent.parent
SAMPLED = [d.name for d in builder.find_definitions() if builder._model_class(d).sampled]


def test_the_instants_a_step_contains():
    clock = SampleClock(0.0, 0.1)
    assert clock.due(0.0, 0.1) == [0.0]
    assert clock.due(0.0, 0.05) == [0.0]
    clock.next = 1
    assert clock.due(0.05, 0.04) == []  # short of the next instant
    assert clock.due(0.05, 0.05) == []  # ends on it: it runs in the next step
    assert clock.due(0.1 + 1e-12, 0.3) == pytest.approx([0.1, 0.2, 0.3])
    assert clock.due(0.1 + 1e-12, 0.3)[0] == 0.1 + 1e-12  # the importer's own time at an instant
    assert clock.at_next(0.1 - 1e-9) and not clock.at_next(0.1 - 1e-6)
    with pytest.raises(ValueError, match="sample period 0.0 s: give a finite time > 0"):
        SampleClock(0.0, 0.0)


def test_every_model_with_a_sample_time_is_sampled():
    assert set(SAMPLED) == {
        "LqgController",
        "EspritIdentifier",
        "Supervisor",
        "FilterBankSupervisor",
        "AlgebraicMassIdentifier",
        "LeastSquaresMassIdentifier",
        "TipController",
    }


def _run(
    fmu: Path, name: str, step: float, period: float, samples: int, hold_every: int = 1, logger=None
) -> tuple[list[float], list[list[float]], list]:
    """Step `fmu` from 0 with `step` over `samples` sample periods. At each step start t the inputs
    are set from t (Real inputs sin(7 t), Integer inputs the index of the sample instant, Boolean
    true), rounded down to a multiple of `hold_every` periods, then the Real outputs are read and
    the step is taken. Returns the times, the outputs at each step start and the log."""
    times, rows = [], []
    with instance(fmu, INTERESTING.get(name), logger=logger, name="sampled") as (slave, md):
        outs = [v.valueReference for v in real_outputs(md)]
        ins = [v.valueReference for v in real_inputs(md) if v.name not in UNDRIVEN.get(name, ())]
        ints = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Integer"]
        bools = [v.valueReference for v in md.modelVariables if v.causality == "input" and v.type == "Boolean"]
        n = round(samples * period / step)
        per_sample = max(1, round(period / step))
        for i in range(n):
            # at a sample instant the same float as when stepped by the period (time-dependent models)
            t = (i // per_sample) * period + (i % per_sample) * step if step < period else i * step
            k = math.floor(t / period + 1e-9) // hold_every * hold_every  # the sample instant whose inputs hold
            if ints:
                slave.setInteger(ints, [k] * len(ints))
            if bools:
                slave.setBoolean(bools, [True] * len(bools))
            if ins:
                slave.setReal(ins, [math.sin(7 * k * period + 0.3 * j) for j in range(len(ins))])
            times.append(t)
            rows.append(list(slave.getReal(outs)))
            slave.doStep(t, step)
    return times, rows


@pytest.mark.integration
@pytest.mark.parametrize("name", SAMPLED)
def test_a_sampled_fmu_takes_steps_finer_and_coarser_than_its_period(project_fmus, name):
    fmu = project_fmus[name]
    md = read_model_description(str(fmu))
    period = float(md.defaultExperiment.stepSize)
    assert md.coSimulation.canHandleVariableCommunicationStepSize
    samples = 90  # the filter bank decides 60 samples after its start (INTERESTING)
    _, at_period = _run(fmu, name, period, period, samples)
    assert any(row != at_period[0] for row in at_period), "the outputs should move, or the test shows nothing"

    # a fifth of the period: the inputs change at every step, the FMU acts only at its sample instants
    # (at an instant reached by five steps the importer's time may be an ulp off the one reached by
    # one, and a model that reads the time, the tip controller's blend, by as much)
    times, fine = _run(fmu, name, period / 5, period, samples)
    for i, row in enumerate(fine):
        assert row == fine[i - i % 5], (times[i], row, fine[i - i % 5])  # held between instants, exactly
    np.testing.assert_allclose(fine[::5], at_period, rtol=1e-13, atol=0)

    # two periods: the inputs of every second instant held over two samples, as the step holds them
    log: list[tuple[int, str]] = []
    _, held = _run(fmu, name, period, period, samples, hold_every=2)
    _, coarse = _run(
        fmu,
        name,
        2 * period,
        period,
        samples,
        logger=lambda env, inst, status, cat, msg: log.append((status, msg.decode())),
    )
    np.testing.assert_allclose(coarse, held[::2], rtol=1e-13, atol=0)
    warnings = [m for s, m in log if "spans 2 samples" in m]
    assert len(warnings) == 1 and "inputs held" in warnings[0] and log[0][0] == 1  # fmi2Warning, once


ADAPTIVE_DROP = PROJECT / "systems" / "paper_a" / "adaptive_drop.ssd"


@pytest.mark.integration
def test_the_adaptive_drop_adapts_at_the_same_instant_when_everything_steps_at_1_300_s(project_fmus):
    """The controller, ESPRIT and the supervisor stepped at 1/300 s instead of their 1/60 s give the
    same run bit for bit; the plant stepped at 1/300 s too (its integration and the vision's view of
    it change by under a millimetre) adapts at the same instant to the same length within 0.01 %."""
    from flexfmu import load_system
    from flexfmu.master.run import execute

    desc = load_system(ADAPTIVE_DROP, stop_time=5.0)
    ours = execute(desc)
    fine = Fraction(1, 300)

    def stepped(names) -> object:
        return execute(
            dataclasses.replace(
                desc,
                components={
                    n: dataclasses.replace(s, step=fine) if n in names else s for n, s in desc.components.items()
                },
            )
        )

    def adapted(r) -> tuple[float, float]:
        i = int(np.argmax(r["supervisor.adapted"] > 0))
        assert r["supervisor.adapted"][i], "it should adapt within the run"
        return float(r.time[i]), float(r["supervisor.pendulum_length_estimate"][-1])

    sampled = stepped({"controller", "esprit", "supervisor"})
    for name in ("controller.hub_torque", "supervisor.pendulum_length_estimate", "esprit.critical_frequency"):
        np.testing.assert_array_equal(sampled[name], ours[name], err_msg=name)
    everything = stepped(set(desc.components))
    assert adapted(everything)[0] == adapted(ours)[0] and 3.9 < adapted(ours)[0] < 4.2
    assert adapted(everything)[1] == pytest.approx(adapted(ours)[1], rel=1e-4)


def test_a_step_of_one_period_from_an_instant_is_the_plain_step():
    clock = SampleClock(0.0, 1 / 60)
    assert clock.one_period(0.0, 1 / 60) and not clock.one_period(0.0, 1 / 300)
    clock.next = 1
    assert clock.one_period(1 / 60, 1 / 60) and not clock.one_period(1 / 120, 1 / 60)
