"""numba's disk cache, kept honest about the functions a kernel compiles from other modules.

numba invalidates the cached machine code of a kernel when the kernel's own source file
changes, not when a function it compiles from another file does: the batched kernels
(:mod:`affenv.envs.batched`, :mod:`affenv.sim.batch_world`) compile the step's shared arithmetic
from the modules of its concepts (the actuators, the sensors, the world, ...), so an edit
there would leave them running the old arithmetic. :func:`drop_stale_machine_code`, called
by such a module at import, removes the cache index of its kernels when one of the modules
they compile from is newer than the index (numba then compiles afresh and writes a new
one). A fresh clone or install has no cache, so this only matters to someone editing the
code (and to the mutation check, whose copies keep the cache of the unmutated tree).
"""

from __future__ import annotations

import sys
from pathlib import Path
from types import ModuleType


def drop_stale_machine_code(module: str, dependencies: tuple[ModuleType, ...]) -> int:
    """Remove the numba cache index files of the kernels of ``module`` (a ``__name__``) that
    are older than any of ``dependencies``' source files; returns how many it removed.

    Only numba's default in-tree cache (``__pycache__`` beside the source) is looked at; a
    cache under ``NUMBA_CACHE_DIR`` is left to its owner.
    """
    source = Path(sys.modules[module].__file__)
    cache = source.parent / "__pycache__"
    if not cache.is_dir():
        return 0
    newest = max(Path(dep.__file__).stat().st_mtime for dep in dependencies)
    removed = 0
    for index in cache.glob(f"{source.stem}.*.nbi"):
        try:
            if index.stat().st_mtime < newest:
                index.unlink()
                removed += 1
        except FileNotFoundError:  # another process removed it first
            continue
    return removed
