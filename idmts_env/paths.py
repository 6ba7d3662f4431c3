"""Where the package finds its bundled data and YAML configs."""

from __future__ import annotations

from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parent
DATA_DIR = PACKAGE_DIR / "data"
"""Package data: the bundled NGSIM I-80 sample."""

REPO_DIR = PACKAGE_DIR.parent
"""The project's clone, where the package is installed from one (``pip install -e .``)."""

NGSIM_PAIRS = REPO_DIR / "data" / "ngsim_i80_pairs.csv.gz"
"""The 228 NGSIM I-80 leader-follower pairs of the project's clone (``data/README.md``); not
part of the installed package."""

_CONFIG_DIRS = (REPO_DIR / "configs", PACKAGE_DIR / "configs")


def repo_file(relpath: str | Path) -> Path:
    """A file of the project's clone (``data/``, ``experiments/``), from any current folder.

    Parameters
    ----------
    relpath : str or pathlib.Path
        Path relative to the clone's root, e.g. ``"data/ngsim_i80_pairs.csv.gz"``.

    Returns
    -------
    pathlib.Path
        The absolute path.

    Raises
    ------
    FileNotFoundError
        Naming the path, where the package was not installed from a clone that has it.
    """
    p = REPO_DIR / relpath
    if not p.exists():
        raise FileNotFoundError(f"{p}: no such file; {relpath} is part of the idmts-env "
                                "repository, not of the installed package: install from a "
                                "clone (pip install -e .)")
    return p


def config_path(kind: str, name: str | Path) -> Path:
    """Resolve a YAML config by path or by name.

    Parameters
    ----------
    kind : str
        The config folder, e.g. ``"populations"`` or ``"agents"``.
    name : str or pathlib.Path
        An existing ``.yaml``/``.yml`` path, or a config name (with or without suffix).

    Returns
    -------
    pathlib.Path
        The path as given if it exists, else ``configs/<kind>/<name>.yaml`` (or ``.yml``) of
        the project checkout, else of the installed package.

    Raises
    ------
    FileNotFoundError
        If there is no such config, listing the configs of ``kind`` that exist.
    """
    p = Path(name)
    if p.suffix in (".yaml", ".yml") and p.exists():
        return p
    stem = p.name if p.suffix not in (".yaml", ".yml") else p.stem
    for root in _CONFIG_DIRS:
        for suffix in (".yaml", ".yml"):
            cand = root / kind / f"{stem}{suffix}"
            if cand.exists():
                return cand
    known = sorted({c.stem for root in _CONFIG_DIRS if (root / kind).is_dir()
                    for c in (root / kind).glob("*.y*ml")})
    raise FileNotFoundError(f"no {kind} config {str(name)!r}; known: {known}")
