"""Runs the code blocks of the README and the documentation pages as tests (Sybil).

Every page is one namespace: its ``python`` blocks run in order, as a reader copies them, in a
fresh scratch folder (the current folder of the page), so a page must define its own names and
files. ``bash`` blocks run in the same folder with ``bash -euo pipefail``, the clone's root in
``$IDMTS_REPO`` and its ``data/``, ``experiments/`` and ``configs/`` linked in (they are
written to run from a clone). Blocks that install, train for minutes or need files the reader
supplies carry the marker ``<!-- skip: next -->`` (Sybil's skip directive) on the line
before, and a shortened form of their command runs in ``tests/test_docs_commands.py``. No
block contacts an address outside this machine.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from sybil import Sybil
from sybil.parsers.markdown import CodeBlockParser, PythonCodeBlockParser, SkipParser

REPO = Path(__file__).resolve().parent
"""The clone's root."""

BASH_TIMEOUT = 600
"""Seconds a documented shell block may take before it counts as failed."""


def _setup(namespace: dict) -> None:
    scratch = Path(tempfile.mkdtemp(prefix="idmts-docs-"))
    namespace["__name__"] = "__main__"   # a page is a script: its main guard runs
    namespace["__scratch__"] = scratch
    namespace["__cwd__"] = os.getcwd()
    os.chdir(scratch)


def _teardown(namespace: dict) -> None:
    os.chdir(namespace["__cwd__"])
    shutil.rmtree(namespace["__scratch__"], ignore_errors=True)
    import matplotlib.pyplot as plt

    plt.close("all")


CLONE_DIRS = ("data", "experiments", "configs", "pyproject.toml")
"""Folders (and the project file) of the clone that shell blocks, written to run from it,
find in their scratch folder (as links, only while a shell block runs: Python blocks must find
files without them)."""


def _run_bash(example) -> str | None:
    env = dict(os.environ, IDMTS_REPO=str(REPO), MPLBACKEND="Agg",
               PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    here = Path.cwd()
    links = [here / d for d in CLONE_DIRS if not (here / d).exists()]
    for link in links:
        link.symlink_to(REPO / link.name)
    try:
        res = subprocess.run(["bash", "-euo", "pipefail", "-c", example.parsed], env=env,
                             capture_output=True, text=True, timeout=BASH_TIMEOUT, cwd=here)
    finally:
        for link in links:
            link.unlink()
    if res.returncode:
        return (f"shell block exited {res.returncode}\n--- stdout\n{res.stdout[-3000:]}"
                f"\n--- stderr\n{res.stderr[-3000:]}")
    return None


pytest_collect_file = Sybil(
    parsers=[PythonCodeBlockParser(), CodeBlockParser("bash", _run_bash), SkipParser()],
    patterns=["README.md", "docs/*.md", "docs/guide/*.md", "agents/README.md"],
    setup=_setup,
    teardown=_teardown,
).pytest()
