"""cffi API-mode build of ``trainer._nl``.

One extension holds the C that Python drives: the shared/ core (needs
learning, Q-learning, policy files, quadruped sensing) and the native
simulation engines in sim/native/.  The cdef is kept in one place,
trainer/cdef/*.h (read in sorted order); the C sources are found by glob, so
adding a .c file to shared/ or sim/native/ needs no edit here.
"""
from pathlib import Path

from cffi import FFI

ROOT = Path(__file__).resolve().parent.parent


def _rel(paths):
    return sorted(str(p.relative_to(ROOT)) for p in paths)


CDEF = "\n".join(p.read_text() for p in sorted((ROOT / "trainer" / "cdef").glob("*.h")))
SOURCES = _rel([*ROOT.glob("shared/*.c"), *ROOT.glob("sim/native/*.c")])
HEADERS = _rel([*ROOT.glob("shared/*.h"), *ROOT.glob("sim/native/*.h")])

ffibuilder = FFI()
ffibuilder.cdef(CDEF)
ffibuilder.set_source(
    "trainer._nl",
    "\n".join(f'#include "{Path(h).name}"' for h in HEADERS),
    sources=SOURCES,
    include_dirs=["shared", "sim/native"],
    libraries=["m"],
    # Same floating-point contract as the C builds (see the Makefile).
    extra_compile_args=["-std=c99", "-O2", "-ffp-contract=off",
                        "-D_POSIX_C_SOURCE=200809L"],
)

if __name__ == "__main__":
    ffibuilder.compile(verbose=True)
