#!/usr/bin/env python3
"""Checks the wheel that `maturin build --release` wrote into DIR: exactly one wheel, tagged
abi3 for CPython >= 3.10, holding the package, its stubs and one extension module that is
stripped (no symbol table, no DWARF), and at most MAX_MB megabytes.

    python3 py/check_wheel.py target/wheels-test
"""

import struct
import sys
import zipfile
from pathlib import Path

MAX_MB = 8.0
REQUIRED = ["invdyn/__init__.py", "invdyn/_invdyn.pyi", "invdyn/py.typed", "invdyn/plot.py"]


def elf_section_names(data: bytes) -> list[str]:
    """Names of the sections of a 64-bit little-endian ELF file."""
    if data[:4] != b"\x7fELF" or data[4] != 2 or data[5] != 1:
        raise ValueError("not a 64-bit little-endian ELF file")
    shoff = struct.unpack_from("<Q", data, 0x28)[0]
    shentsize, shnum, shstrndx = struct.unpack_from("<HHH", data, 0x3A)
    headers = [struct.unpack_from("<IIQQQQIIQQ", data, shoff + i * shentsize) for i in range(shnum)]
    strtab = headers[shstrndx]
    names = data[strtab[4] : strtab[4] + strtab[5]]
    return [names[h[0] : names.index(b"\0", h[0])].decode() for h in headers]


def main(folder: str) -> int:
    wheels = sorted(Path(folder).glob("*.whl"))
    if len(wheels) != 1:
        print(f"error: expected one wheel in {folder}, found {[w.name for w in wheels]}")
        return 1
    wheel = wheels[0]
    ext, ext_mb = [], 0.0
    problems = []
    tags = wheel.stem.split("-")
    if len(tags) < 5 or tags[-3] != "cp310" or tags[-2] != "abi3":
        problems.append(f"wheel {wheel.name} is not tagged cp310-abi3")
    size_mb = wheel.stat().st_size / 1e6
    if size_mb > MAX_MB:
        problems.append(f"wheel is {size_mb:.1f} MB, more than {MAX_MB} MB")
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        problems += [f"wheel lacks {r}" for r in REQUIRED if r not in names]
        ext = [n for n in names if n.startswith("invdyn/_invdyn") and n.endswith((".so", ".pyd"))]
        if len(ext) != 1:
            problems.append(f"expected one extension module, found {ext}")
        elif ext[0].endswith(".so"):
            data = z.read(ext[0])
            sections = elf_section_names(data)
            debug = [s for s in sections if s.startswith(".debug") or s == ".symtab"]
            if debug:
                problems.append(f"{ext[0]} is not stripped: it has {debug}")
            ext_mb = len(data) / 1e6
    for p in problems:
        print(f"error: {p}")
    if problems:
        return 1
    print(f"wheel ok: {wheel.name}, {size_mb:.1f} MB ({ext[0]}: {ext_mb:.1f} MB, stripped)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "target/wheels-test"))
