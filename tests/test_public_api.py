"""The public names users rely on (README, docs reference) and the `idmts` command line."""

import inspect
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import idmts_env
from idmts_env import cli
from idmts_env.models import (
    DriverParams,
    acceleration,
    equilibrium_flow,
    equilibrium_speed,
    regime,
    task_saturation,
)
from idmts_env.sim import follow_leader


def test_registration_is_idempotent_and_ids_exist():
    idmts_env.register_envs()
    idmts_env.register_envs()
    for env_id in ("idmts/highway-v1", "idmts/distraction-v1", "idmts/platoon-v1"):
        assert env_id in gym.registry


def test_documented_signatures():
    sig = inspect.signature(acceleration)
    assert list(sig.parameters)[:5] == ["model", "s", "v", "dv", "params"]
    assert {"demand", "capacity"} <= set(sig.parameters)
    assert list(inspect.signature(regime).parameters)[:4] == ["s", "v", "dv", "params"]
    assert list(inspect.signature(follow_leader).parameters)[:8] == [
        "model", "params", "t", "leader_x", "leader_v", "leader_length", "x0", "v0"]
    p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=33.3, T=1.2, delta=0.8, gamma=3.0)
    # capacity=1.0 as documented is the same as the default (the driver's own capacity 1)
    assert acceleration("idmts", 30.0, 20.0, 0.0, p, demand=0.2, capacity=1.0) == \
        acceleration("idmts", 30.0, 20.0, 0.0, p, demand=0.2)
    assert task_saturation(30.0, 20.0, p, 0.2, 2.0) == pytest.approx((0.8 + 0.2) / 2)
    assert equilibrium_speed(np.array([10.0, 50.0]), p).shape == (2,)
    assert np.all(equilibrium_flow(np.array([0.01, 0.05]), p) > 0)
    tr = follow_leader("idmts", p.replace(delta=np.array([0.2, 0.5, 0.8])), np.arange(50) * 0.1,
                       100 + np.arange(50) * 2.0, np.full(50, 20.0), 5.0, 0.0, 20.0)
    for name in ("x", "v", "gap", "acc", "regime"):
        assert getattr(tr, name).shape == (3, 50)


def test_model_names_are_checked():
    p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=33.3, T=1.2)
    with pytest.raises(ValueError, match="unknown model 'gipps'"):
        acceleration("gipps", 30.0, 20.0, 0.0, p)
    with pytest.raises(ValueError, match="demand"):
        acceleration("idmts", 30.0, 20.0, 0.0, p, demand=-1.0)


def test_cli_every_command_has_help(capsys):
    parser = cli.build_parser()
    names = set(parser._subparsers._group_actions[0].choices)
    assert names == set(cli.COMMANDS)
    for name in names:
        with pytest.raises(SystemExit) as exc:
            cli.main([name, "--help"])
        assert exc.value.code == 0
        assert "usage: idmts " + name in capsys.readouterr().out


def test_cli_simulate_demo_runs_in_a_fresh_process():
    out = subprocess.run([sys.executable, "-m", "idmts_env.cli", "simulate", "--demand", "0.3"],
                         capture_output=True, text=True, timeout=120, check=True).stdout
    rows = [line.split() for line in out.splitlines()[1:]]
    assert len(rows) == 13 and {r[-1] for r in rows} <= {"FDR", "CFR", "BAR"}
    assert "BAR" in {r[-1] for r in rows}  # the phone call makes the risk-averse driver adapt


def test_model_comes_first_or_by_keyword_everywhere():
    from idmts_env import models as m

    p = DriverParams(a=1.0, b=1.5, s0=2.0, v0=33.3, T=1.2, delta=0.8, gamma=3.0)
    s, v = np.array([15.0, 30.0, 60.0]), np.array([8.0, 20.0, 25.0])
    # IDM+ and IDMTS differ at these states, so a model silently dropped would show
    assert not np.array_equal(m.regime(s, v, 0.0, p, model="idm+"), m.regime(s, v, 0.0, p))
    for f, args in [(m.regime, (s, v, 0.0, p)), (m.equilibrium_speed, (s, p)),
                    (m.equilibrium_gap, (v, p)), (m.equilibrium_flow, (1.0 / s, p)),
                    (m.string_stability_margin, (v, p)), (m.equilibrium_regime, (v, p)),
                    (m.partial_derivatives, (s, v, 0.0, p))]:
        first, keyword = f("idm+", *args), f(*args, model="idm+")
        np.testing.assert_array_equal(np.asarray(first), np.asarray(keyword))
        with pytest.raises(TypeError, match="model twice"):
            f("idm+", *args, model="idmts")
    np.testing.assert_array_equal(acceleration(model="idm+", s=s, v=v, dv=0.0, params=p),
                                  acceleration("idm+", s, v, 0.0, p))
    with pytest.raises(TypeError, match="demand must be a number"):
        m.equilibrium_speed(s, p, "idm+")  # a model name where the demand goes
    assert m.model_name("IDMplus") == "idm+" and m.model_id("idm_plus") == m.IDM_PLUS
    with pytest.raises(ValueError, match="unknown model id 7"):
        m.model_id(7)


def test_import_idmts_env_alone_makes_highway_env_ids_available():
    """The README's first highway-env snippet, in a fresh interpreter that never imports
    highway_env itself (Gymnasium 1.x does not load it)."""
    import subprocess
    import sys

    code = ("import gymnasium as gym\nimport idmts_env\n"
            "env = gym.make('highway-v0', config={'other_vehicles_type': "
            "'idmts_env.vehicles.IDMTSVehicle'})\nobs, _ = env.reset(seed=0)\n"
            "print(type(env.unwrapped.road.vehicles[1]).__name__)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "IDMTSVehicle"


def test_repo_file_finds_clone_files_from_any_folder_and_names_a_missing_one(tmp_path,
                                                                            monkeypatch):
    from idmts_env.paths import repo_file

    monkeypatch.chdir(tmp_path)
    assert repo_file("data/ngsim_i80_pairs.csv.gz").is_file()
    with pytest.raises(FileNotFoundError, match="data/no_such.csv: no such file"):
        repo_file("data/no_such.csv")
