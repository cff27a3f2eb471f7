"""Where the FMUs a process runs are unzipped: an `Extractions` unzips each FMU file once per
version (path, modification time, size) into a folder of its own, removed by close() or when the
object goes (at the latest, at exit).

The Python code an FMU runs stays imported after its run ends, and may import more of its own
files in a later run: so the components of a process share one, `shared`, for the process's life.
A host that wants its own (a test, a long-lived service that closes it between jobs) passes one to
the components it makes (component3.fmu_component)."""

from __future__ import annotations

import shutil
import tempfile
import weakref
from pathlib import Path
from typing import Any

from fmpy import extract


class Extractions:
    def __init__(self, prefix: str = "flexfmu_fmus_") -> None:
        self._prefix = prefix
        self._root: Path | None = None
        self._done: dict[tuple[str, int, int], Path] = {}
        self._remove: weakref.finalize[Any, Extractions] | None = None

    def __call__(self, fmu: Path) -> Path:
        """The folder `fmu` is unzipped in (unzipped now if this version of the file is not yet)."""
        st = fmu.stat()
        key = (str(fmu.resolve()), st.st_mtime_ns, st.st_size)
        if key not in self._done:
            if self._root is None:
                self._root = Path(tempfile.mkdtemp(prefix=self._prefix))
                self._remove = weakref.finalize(self, shutil.rmtree, self._root, True)
            target = self._root / f"{len(self._done)}_{fmu.stem}"
            extract(str(fmu), str(target))
            self._done[key] = target
        return self._done[key]

    def close(self) -> None:
        """Remove every extraction now; the next call unzips afresh."""
        if self._remove is not None:
            self._remove.detach()  # the removal is done here, whatever became of the finalizer
        if self._root is not None:
            shutil.rmtree(self._root, ignore_errors=True)
        self._root, self._remove = None, None
        self._done.clear()


shared = Extractions()  # the process's: see the module's docstring
