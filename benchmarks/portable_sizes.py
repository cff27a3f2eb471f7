"""Sizes of the portable FMUs (flexfmu build --portable) and where their bytes go.

Prints, for every FMU, the file size of the normal and the portable build, and the portable one's
compressed bytes by part: the interpreter (libpython), the standard library (zipped byte code and
extension modules), each bundled third-party package (with its *.libs), and the rest (the model's
own code, pythonfmu's files and binaries). Builds what is missing or stale first.

    python benchmarks/portable_sizes.py
"""

from __future__ import annotations

import collections
import zipfile
from pathlib import Path

from flexfmu.packaging import builder

MB = 1024 * 1024


def part_of(name: str) -> str:
    if name.startswith("binaries/linux64/libpython"):
        return "libpython"
    if name.startswith("resources/python/lib/"):
        return "stdlib"
    if name.startswith("resources/python/site-packages/"):
        top = name.split("/")[3]
        return top.removesuffix(".libs").removesuffix(".py").split("-")[0].lower()
    return "model+pythonfmu"


def breakdown(fmu: Path) -> dict[str, int]:
    parts: dict[str, int] = collections.Counter()
    with zipfile.ZipFile(fmu) as z:
        for item in z.infolist():
            parts[part_of(item.filename)] += item.compress_size
    return dict(parts)


def main() -> None:
    normal = {p.stem: p for p in builder.build_fmus()}
    portable = {p.stem: p for p in builder.build_fmus(portable=True)}
    print(f"{'FMU':<28}{'normal':>9}{'portable':>10}   portable, by part (MB compressed)")
    for name, path in portable.items():
        parts = breakdown(path)
        fixed = ["libpython", "stdlib", "model+pythonfmu"]
        rest = sorted((k for k in parts if k not in fixed), key=lambda k: -parts[k])
        text = ", ".join(f"{k} {parts[k] / MB:.1f}" for k in fixed + rest)
        print(f"{name:<28}{normal[name].stat().st_size / MB:>8.1f}M{path.stat().st_size / MB:>9.1f}M   {text}")


if __name__ == "__main__":
    main()
