"""Training recipes: one YAML file per agent, in the spirit of rl-baselines3-zoo.

A recipe names the algorithm, hyperparameters, environment, budget and evaluation.

Layout of ``configs/agents/<name>.yaml``::

    name: ppo_platoon
    algo: ppo                    # ppo | sac | dqn
    env: idmts/platoon-v1        # a registered id
    env_config: {duration: 300}  # passed as gym.make(env, config=env_config)
    n_envs: 4
    vec_env: auto                # auto (subproc if n_envs > 1) | subproc | dummy | native
    seed: 0
    total_timesteps: 200000      # the budget (env steps over all envs)
    policy: MlpPolicy
    hyperparams: {learning_rate: 3.0e-4, n_steps: 256, policy_kwargs: {net_arch: [64, 64]}}
    eval: {freq: 10000, episodes: 5, deterministic: true}   # freq in env steps over all envs
    checkpoint: {freq: 20000}    # env steps over all envs; replay buffer saved for sac/dqn
    torch_threads: 1

Every key is validated: an unknown key (top level, in ``eval``/``checkpoint``, or a
hyperparameter the algorithm does not take) raises ``ValueError`` naming it.
"""

from __future__ import annotations

import copy
import inspect
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml

from ..paths import config_path

ALGOS: tuple[str, ...] = ("ppo", "sac", "dqn", "recurrentppo")
"""Supported algorithms: Stable-Baselines3's PPO, SAC and DQN, and sb3-contrib's RecurrentPPO
(an LSTM policy, ``policy: MlpLstmPolicy``)."""

VEC_ENVS: tuple[str, ...] = ("auto", "subproc", "dummy", "native")
"""How a recipe's copies run: ``auto`` (subprocesses when more than one), ``subproc``,
``dummy`` (one process) or ``native`` (the env's own compiled vector env,
``idmts_env.rl.vec_env``)."""

OFF_POLICY: tuple[str, ...] = ("sac", "dqn")
"""Algorithms with a replay buffer (saved with checkpoints, reloaded on resume)."""

ACTIVATIONS: tuple[str, ...] = ("tanh", "relu", "elu", "leaky_relu", "gelu")

_TOP_KEYS = ("name", "algo", "env", "env_config", "n_envs", "vec_env", "seed",
             "total_timesteps", "policy", "hyperparams", "eval", "checkpoint", "torch_threads",
             "notes")
_EVAL_KEYS = ("freq", "episodes", "deterministic")
_CKPT_KEYS = ("freq",)
_RESERVED = ("policy", "env", "seed", "tensorboard_log", "verbose", "device",
             "_init_setup_model")

# shorthand env names accepted by --env
ENV_ALIASES: dict[str, str] = {
    "platoon": "idmts/platoon-v1",
    "highway": "idmts/highway-v1",
    "distraction": "idmts/distraction-v1",
    "workload": "idmts/workload-v0",
}


def algo_class(algo: str) -> type:
    """The Stable-Baselines3 class of an algorithm.

    Parameters
    ----------
    algo : str
        One of ``ALGOS`` (case-insensitive).

    Returns
    -------
    type
        The algorithm class.

    Raises
    ------
    ValueError
        If ``algo`` is unknown.
    """
    key = str(algo).lower()
    if key not in ALGOS:
        raise ValueError(f"algo: unknown algorithm {algo!r}; expected one of {list(ALGOS)}")
    if key == "recurrentppo":
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO
    import stable_baselines3 as sb3

    return getattr(sb3, key.upper())


def resolve_env_id(env: str) -> str:
    """A registered env id from an id or a shorthand.

    Parameters
    ----------
    env : str
        An env id or a key of ``ENV_ALIASES`` (``platoon``, ``highway``, ``distraction``).

    Returns
    -------
    str
        The env id.
    """
    return ENV_ALIASES.get(str(env), str(env))


@dataclass
class Recipe:
    """A validated training recipe (see the module docstring for the keys)."""

    name: str
    algo: str
    env: str
    env_config: dict[str, Any] = field(default_factory=dict)
    n_envs: int = 1
    vec_env: str = "auto"
    seed: int = 0
    total_timesteps: int = 100_000
    policy: str = "MlpPolicy"
    hyperparams: dict[str, Any] = field(default_factory=dict)
    eval: dict[str, Any] = field(default_factory=lambda: {"freq": 10_000, "episodes": 5,
                                                          "deterministic": True})
    checkpoint: dict[str, Any] = field(default_factory=lambda: {"freq": 20_000})
    torch_threads: int = 1
    notes: str = ""

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, d: Mapping[str, Any], where: str = "recipe") -> Recipe:
        """Build and validate a recipe from a mapping.

        Parameters
        ----------
        d : Mapping
            The recipe's keys (see the module docstring).
        where : str
            Name of the source, used in error messages.

        Returns
        -------
        Recipe
            The validated recipe.

        Raises
        ------
        ValueError
            If a key is unknown, missing or invalid (the message names it).
        """
        if not isinstance(d, Mapping):
            raise ValueError(f"{where}: expected a mapping, got {type(d).__name__}")
        unknown = sorted(set(d) - set(_TOP_KEYS))
        if unknown:
            raise ValueError(f"{where}: unknown key(s) {unknown}; allowed {list(_TOP_KEYS)}")
        for key in ("algo", "env"):
            if key not in d:
                raise ValueError(f"{where}: missing key {key!r}")
        base = cls(name=str(d.get("name") or f"{d['algo']}_{d['env']}".replace("/", "_")),
                   algo=str(d["algo"]).lower(), env=resolve_env_id(d["env"]))
        values = asdict(base)
        if base.algo == "recurrentppo":
            values["policy"] = "MlpLstmPolicy"      # its default: an LSTM before the heads
        for key in ("env_config", "hyperparams"):
            if d.get(key) is not None:
                if not isinstance(d[key], Mapping):
                    raise ValueError(f"{where}: {key!r} must be a mapping")
                values[key] = copy.deepcopy(dict(d[key]))
        for key, sub_keys in (("eval", _EVAL_KEYS), ("checkpoint", _CKPT_KEYS)):
            if d.get(key) is not None:
                if not isinstance(d[key], Mapping):
                    raise ValueError(f"{where}: {key!r} must be a mapping")
                bad = sorted(set(d[key]) - set(sub_keys))
                if bad:
                    raise ValueError(f"{where}: unknown key(s) {bad} in {key!r}; allowed "
                                     f"{list(sub_keys)}")
                values[key].update(d[key])
        for key in ("n_envs", "vec_env", "seed", "total_timesteps", "policy", "torch_threads",
                    "notes"):
            if d.get(key) is not None:
                values[key] = d[key]
        r = cls(**values)
        r.validate(where)
        return r

    @classmethod
    def from_yaml(cls, path_or_name: str | Path) -> Recipe:
        """Load a recipe from YAML.

        Parameters
        ----------
        path_or_name : str or Path
            A name under ``configs/agents`` (without ``.yaml``) or a YAML path.

        Returns
        -------
        Recipe
            The validated recipe.

        Raises
        ------
        FileNotFoundError
            If no such recipe exists.
        ValueError
            If the recipe is invalid.
        """
        path = config_path("agents", path_or_name)
        with open(path) as fh:
            data = yaml.safe_load(fh)
        return cls.from_dict(data or {}, where=str(path))

    def to_dict(self) -> dict[str, Any]:
        """The recipe as plain data.

        Returns
        -------
        dict
            A YAML-serialisable deep copy.
        """
        return copy.deepcopy(asdict(self))

    def to_yaml(self, path: str | Path) -> Path:
        """Write the recipe as YAML.

        Parameters
        ----------
        path : str or Path
            Output file (parent folders are created).

        Returns
        -------
        Path
            The written file.
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "w") as fh:
            yaml.safe_dump(self.to_dict(), fh, sort_keys=False)
        return path

    # -- validation ---------------------------------------------------------------------------
    def validate(self, where: str = "recipe") -> None:
        """Check every field.

        Parameters
        ----------
        where : str
            Name of the source, used in error messages.

        Raises
        ------
        ValueError
            If a field is invalid (the message names the key).
        """
        cls = algo_class(self.algo)
        for key, low in (("n_envs", 1), ("total_timesteps", 1), ("torch_threads", 1)):
            val = getattr(self, key)
            if isinstance(val, bool) or not isinstance(val, int) or val < low:
                raise ValueError(f"{where}: {key!r} must be an integer >= {low}, got {val!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ValueError(f"{where}: 'seed' must be an integer, got {self.seed!r}")
        if self.vec_env not in VEC_ENVS:
            raise ValueError(f"{where}: 'vec_env' must be one of {', '.join(VEC_ENVS)}, got "
                             f"{self.vec_env!r}")
        accepted = set(inspect.signature(cls.__init__).parameters) - {"self", *_RESERVED}
        bad = sorted(set(self.hyperparams) - accepted)
        if bad:
            raise ValueError(f"{where}: hyperparams: unknown key(s) {bad} for {self.algo}; "
                             f"allowed {sorted(accepted)}")
        pk = self.hyperparams.get("policy_kwargs") or {}
        if not isinstance(pk, Mapping):
            raise ValueError(f"{where}: hyperparams.policy_kwargs must be a mapping")
        act = pk.get("activation_fn")
        if act is not None and str(act).lower() not in ACTIVATIONS:
            raise ValueError(f"{where}: hyperparams.policy_kwargs.activation_fn {act!r}; "
                             f"expected one of {list(ACTIVATIONS)}")
        for key in ("freq", "episodes"):
            val = self.eval.get(key)
            if isinstance(val, bool) or not isinstance(val, int) or val < 0:
                raise ValueError(f"{where}: eval.{key} must be an integer >= 0, got {val!r}")
        val = self.checkpoint.get("freq")
        if isinstance(val, bool) or not isinstance(val, int) or val < 0:
            raise ValueError(f"{where}: checkpoint.freq must be an integer >= 0, got {val!r}")
        if not isinstance(self.env_config, Mapping):
            raise ValueError(f"{where}: 'env_config' must be a mapping")

    def algo_kwargs(self) -> dict[str, Any]:
        """Constructor keyword arguments for the algorithm.

        Returns
        -------
        dict
            The hyperparameters with activation names resolved to ``torch.nn`` classes and a
            list ``train_freq`` turned into a tuple.
        """
        import torch.nn as nn

        kw = copy.deepcopy(self.hyperparams)
        pk = dict(kw.get("policy_kwargs") or {})
        if "activation_fn" in pk:
            pk["activation_fn"] = {"tanh": nn.Tanh, "relu": nn.ReLU, "elu": nn.ELU,
                                   "leaky_relu": nn.LeakyReLU,
                                   "gelu": nn.GELU}[str(pk["activation_fn"]).lower()]
        if pk:
            kw["policy_kwargs"] = pk
        if isinstance(kw.get("train_freq"), list):
            kw["train_freq"] = tuple(kw["train_freq"])
        return kw

    def with_overrides(self, **changes: Any) -> Recipe:
        """A validated copy with some top-level fields changed.

        Parameters
        ----------
        **changes : Any
            New field values (None: unchanged); mappings are merged into ``hyperparams``,
            ``env_config``, ``eval`` and ``checkpoint``.

        Returns
        -------
        Recipe
            The new recipe.

        Raises
        ------
        ValueError
            If a key is unknown or a value invalid.
        """
        d = self.to_dict()
        for key, val in changes.items():
            if val is None:
                continue
            if key not in d:
                raise ValueError(f"unknown recipe key {key!r}")
            if key in ("hyperparams", "env_config", "eval", "checkpoint"):
                d[key] = {**d[key], **val}
            else:
                d[key] = val
        return Recipe.from_dict(d, where=f"recipe {self.name}")


def default_recipe(env: str, algo: str) -> Recipe:
    """The stock recipe of an environment and algorithm.

    Parameters
    ----------
    env : str
        Env id or shorthand.
    algo : str
        One of ``ALGOS``.

    Returns
    -------
    Recipe
        ``configs/agents/<algo>_<env short name>.yaml`` if it exists, else a bare recipe with
        the algorithm's library defaults.
    """
    env_id = resolve_env_id(env)
    short = env_id.split("/")[-1].rsplit("-v", 1)[0]
    try:
        return Recipe.from_yaml(f"{algo.lower()}_{short}")
    except FileNotFoundError:
        return Recipe.from_dict({"algo": algo, "env": env_id})


__all__ = ["ALGOS", "ENV_ALIASES", "OFF_POLICY", "Recipe", "algo_class", "default_recipe",
           "resolve_env_id"]
