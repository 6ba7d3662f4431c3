"""Keep numba's on-disk cache consistent with the law's source.

numba invalidates a cached kernel only when the kernel's own file changes, but the kernels of
``idmts_env.sim``, ``idmts_env.envs`` and ``idmts_env.analysis`` inline the law and the
integrator from other files. This module fingerprints those sources and drops the package's
cached kernels when the fingerprint changes (an upgrade or an edit), before any is loaded.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

_ROOT = Path(__file__).resolve().parent
_SOURCES = ("models/laws.py", "sim/integrator.py", "sim/perception.py", "sim/follow.py",
            "sim/chain.py", "sim/random.py")
_STAMP = _ROOT / "__pycache__" / "numba_sources.sha1"


def refresh() -> None:
    """Delete stale ``*.nbi`` / ``*.nbc`` files of the package when the inlined sources changed.

    Silently does nothing where the package directory is read-only.
    """
    h = hashlib.sha1()
    for rel in _SOURCES:
        try:
            h.update((_ROOT / rel).read_bytes())
        except OSError:
            return
    digest = h.hexdigest()
    try:
        if _STAMP.exists() and _STAMP.read_text().strip() == digest:
            return
        for pattern in ("*.nbi", "*.nbc"):
            for f in _ROOT.rglob(pattern):
                f.unlink(missing_ok=True)
        _STAMP.parent.mkdir(exist_ok=True)
        _STAMP.write_text(digest)
    except OSError:
        pass
