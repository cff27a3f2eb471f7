"""A plain pythonfmu FMU, built with pythonfmu's own builder (no flexfmu code, no loader shim): a
gain that raises at t = 0.5 s. It stands for a third-party FMU whose error text reaches the user
only if the importer instantiates it with logging on."""
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class RaisingGain(Fmi2Slave):
    author = "a third party"
    description = "y = 2 u; raises RuntimeError at t = 0.5 s"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.register_variable(Real("u", causality=Fmi2Causality.input))
        self.register_variable(Real("y", causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        if current_time >= 0.5 - 1e-9:
            raise RuntimeError(f"deliberate failure at t={current_time:g}")
        self.y = 2.0 * self.u
        return True
