"""A writable place for numba's on-disk cache, chosen before numba is imported.

numba caches compiled code next to the source (``__pycache__``) or, when that is read-only, in a
per-user folder; with a read-only install and an unwritable home it cannot cache at all and the
first ``@njit(cache=True)`` raises. Then mascot points ``NUMBA_CACHE_DIR`` at a folder of its own
in the temporary directory.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        probe = folder / f".mascot-probe-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
        return True
    except OSError:
        return False


def ensure_writable_numba_cache() -> None:
    """Set NUMBA_CACHE_DIR to a temporary folder when neither default location is writable."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return
    package = Path(__file__).resolve().parent / "__pycache__"
    home = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    if _writable(package) or _writable(Path(home) / "numba"):
        return
    fallback = Path(tempfile.gettempdir()) / f"mascot-numba-{os.getuid() if hasattr(os, 'getuid') else 'user'}"
    if _writable(fallback):
        os.environ["NUMBA_CACHE_DIR"] = str(fallback)
