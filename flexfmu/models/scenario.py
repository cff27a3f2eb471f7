"""Scenario: time-table signals (steps, ramps, pulses, held values) as outputs.

Commands, disturbances and events of an experiment are signals of time. A scenario holds them in a
table whose first column is time (s) and whose other columns are the signals `signal_1` to
`signal_4`. Between rows a signal is held (interpolation "hold": steps, pulses, held values) or
interpolated linearly ("linear": ramps). Two rows with the same time make a jump at that time.

The table is the `table` parameter ("0, 0; 1, 0.6; 3, 0.6", rows split by ';' or new lines, values
by ',' or blanks) or a CSV file named by `table_file` (same layout, '#' comments allowed; a relative
path is looked up in the working directory, then in the FMU's resources).
"""

from __future__ import annotations

import os

import numpy as np

from ..model import Model
from ..variables import Variable

N_SIGNALS = 4
_EPS = 1e-9  # s: a time within this of a row's time counts as reaching it


def parse_table(text: str, source: str = "table") -> np.ndarray:
    """Parse a time table into an array of shape (rows, 1 + N_SIGNALS)."""
    rows = []
    for lineno, raw in enumerate(text.replace(";", "\n").splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        try:
            values = [float(x) for x in line.replace(",", " ").split()]
        except ValueError:
            raise ValueError(f"{source}: row {lineno} {line!r} is not a list of numbers") from None
        if len(values) > 1 + N_SIGNALS:
            raise ValueError(f"{source}: row {lineno} has {len(values)} columns; at most time and {N_SIGNALS} signals")
        rows.append(values + [0.0] * (1 + N_SIGNALS - len(values)))
    if not rows:
        raise ValueError(f"{source}: the table is empty; give at least one row 'time, value, ...'")
    table = np.array(rows, dtype=float)
    if not np.all(np.isfinite(table)):
        raise ValueError(f"{source}: the table holds a NaN or infinite value")
    if np.any(np.diff(table[:, 0]) < 0):
        raise ValueError(f"{source}: times must not decrease from row to row")
    return table


class Scenario(Model):
    """Time-table signals: steps, ramps, pulses and held values of an experiment."""

    variables = (
        Variable("table", "parameter", "0, 0", description="Rows 'time, signal_1, ..., signal_4' separated by ';'"),
        Variable(
            "table_file", "parameter", "", description="CSV file with the table; overrides `table` when not empty"
        ),
        Variable(
            "interpolation",
            "parameter",
            "hold",
            description="'hold' or 'linear' for all signals, or one of them per signal, comma separated",
        ),
        *(Variable(f"signal_{i}", "output", 0.0, description=f"Scenario signal {i}") for i in range(1, N_SIGNALS + 1)),
    )

    resource_dir: str | None = None

    def initialize(self, start_time: float) -> None:
        if self.table_file:
            path = self._find(self.table_file)
            with open(path) as f:
                self._table = parse_table(f.read(), source=path)
        else:
            self._table = parse_table(self.table, source="parameter 'table'")
        modes = [m.strip() for m in self.interpolation.split(",")]
        if len(modes) == 1:
            modes = modes * N_SIGNALS
        if len(modes) != N_SIGNALS or any(m not in ("hold", "linear") for m in modes):
            raise ValueError(
                f"parameter 'interpolation' = {self.interpolation!r}: give 'hold' or 'linear', "
                f"once or {N_SIGNALS} times separated by commas"
            )
        self._linear = [m == "linear" for m in modes]
        self._set_outputs(start_time)

    def _find(self, name: str) -> str:
        candidates = [name]
        if not os.path.isabs(name) and self.resource_dir:
            candidates.append(os.path.join(self.resource_dir, name))
        for c in candidates:
            if os.path.isfile(c):
                return c
        raise FileNotFoundError(f"parameter 'table_file': no file {name!r} (looked in {candidates})")

    def values_at(self, time: float) -> np.ndarray:
        """The signals at `time`."""
        times = self._table[:, 0]
        held = self._table[max(int(np.searchsorted(times, time + _EPS, side="right")) - 1, 0), 1:]
        out = held.copy()
        for j, linear in enumerate(self._linear):
            if linear:
                out[j] = np.interp(time, times, self._table[:, 1 + j])
        return out

    def _set_outputs(self, time: float) -> None:
        for i, value in enumerate(self.values_at(time), start=1):
            setattr(self, f"signal_{i}", float(value))

    def step(self, time: float, step_size: float) -> None:
        self._set_outputs(time + step_size)
