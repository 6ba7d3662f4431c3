"""Shortened forms of the documented commands that the docs test skips (``<!-- skip: next -->``:
they install, run for minutes or need the reader's own files), run as a reader would, from a
scratch folder. The install lines themselves are what ``.ci/run`` executes. Training, figures,
sensitivity, recovery and raw-data extraction have their own command tests (``test_rl.py``,
``test_analysis.py``, ``test_calibration_sensitivity.py``, ``test_calibration_recovery_study.py``,
``test_data_command.py``).
"""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
IDMTS = [sys.executable, "-m", "idmts_env.cli"]
TINY = ["--pop", "8", "--iters", "2", "--polish-starts", "2", "--polish-maxfev", "40",
        "--polish-kicks", "0", "--polish-finish", "0", "--no-progress"]


def run(args, cwd, timeout=300):
    env = dict(os.environ, MPLBACKEND="Agg")
    return subprocess.run(IDMTS + args, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)


def test_readme_main_job_writes_its_outputs_to_the_default_folder(tmp_path):
    """``idmts calibrate`` on the bundled sample (the README's first command, fewer whales)."""
    res = run(["calibrate", *TINY, "--limit", "3"], tmp_path)
    assert res.returncode == 0, res.stderr
    out = tmp_path / "idmts-calibration"
    for f in ("params.csv", "summary.md", "population_idm+.yaml", "population_idmts.yaml"):
        assert (out / f).is_file(), f


def test_ngsim_calibration_command_runs_from_a_clone(tmp_path):
    """The guides' NGSIM command with two worker processes, on 2 pairs of the clone's file."""
    data = REPO / "data" / "ngsim_i80_pairs.csv.gz"
    res = run(["calibrate", "--data", str(data), "--filter", "paper", "--workers", "2",
               "--limit", "2", *TINY, "--out", "runs/ngsim"], tmp_path)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "runs" / "ngsim" / "params.csv").is_file()


def test_sumo_with_own_scenario_writes_fcd_into_the_out_folder(tmp_path):
    """``idmts sumo --net NETWORK.net.xml --routes ROUTES.rou.xml ... --fcd fcd.csv --out DIR``
    with a generated scenario standing for the reader's files: the FCD goes to DIR/fcd.csv."""
    pytest.importorskip("libsumo")
    from idmts_env.sumo import example

    sc = example("road", tmp_path / "mine")
    res = run(["sumo", "--net", str(sc.net), "--routes", str(sc.routes), "--end", "20",
               "--control", "car=idmts:ngsim_i80", "--fcd", "fcd.csv", "--out", "runs/sumo"],
              tmp_path)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "runs" / "sumo" / "fcd.csv").is_file()
    assert (tmp_path / "runs" / "sumo" / "summary.json").is_file()


def _pages():
    return [REPO / "README.md", REPO / "agents" / "README.md",
            *sorted((REPO / "docs").glob("*.md")), *sorted((REPO / "docs" / "guide").glob("*.md"))]


def test_every_skip_marker_precedes_a_code_block_and_no_page_names_a_private_address():
    """A marker that does not sit right above a fenced block would skip the wrong thing; the
    docs give placeholders (tcp://SCHEDULER:8786), never an address that looks real."""
    private = re.compile(r"\b(10\.\d+\.\d+\.\d+|192\.168\.\d+\.\d+|172\.(1[6-9]|2\d|3[01])\.\d+"
                         r"\.\d+)\b")
    for page in _pages():
        lines = page.read_text().splitlines()
        for i, line in enumerate(lines):
            if "<!-- skip: next -->" in line:
                assert i + 1 < len(lines) and lines[i + 1].lstrip().startswith("```"), \
                    f"{page.name}:{i + 1}"
        assert not private.search(page.read_text()), page.name
        assert 'idmts-env[' not in page.read_text(), f"{page.name}: pip install -e '.[...]'"
