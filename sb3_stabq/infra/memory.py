"""Readings of this process's memory: resident set size and glibc's heap counters (Linux)."""

from __future__ import annotations

import ctypes
from pathlib import Path

MB = 2**20


class _MallInfo2(ctypes.Structure):
    _fields_ = [
        (name, ctypes.c_size_t)
        for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd", "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")
    ]


def rss_mb() -> float:
    """Resident set size of this process in MB (``VmRSS`` of ``/proc/self/status``)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError("VmRSS not found in /proc/self/status")


def heap_mb() -> dict[str, float]:
    """
    glibc's ``mallinfo2`` counters in MB: ``heap_held`` (heap the allocator holds, all arenas), ``heap_in_use``
    (the part of it allocated) and ``mmapped`` (chunks in their own mappings). A heap held far above its use
    is fragmentation; a heap in use that grows with the number of updates is a leak. Empty where the C library
    is not glibc >= 2.33.
    """
    try:
        mallinfo2 = ctypes.CDLL("libc.so.6").mallinfo2
    except (OSError, AttributeError):
        return {}
    mallinfo2.restype = _MallInfo2
    info = mallinfo2()
    return {"heap_held": info.arena / MB, "heap_in_use": info.uordblks / MB, "mmapped": info.hblkhd / MB}
