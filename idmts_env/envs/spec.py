"""Declarative environment specs: every config key declared once, with everything derived.

Each environment class holds its ``config_spec``, an ``EnvSpec`` of one ``Key`` per config
key (default, type and range, unit, one line of doc). From it come the env's
``default_config()``, the check of every typed key (``EnvSpec.check``, which names the key and
the range it broke), the key list of the env's docstring, the key table of its guide page and
its defaults file ``configs/envs/<name>.yaml``. Those three texts are written by ``python -m
idmts_env.envs.spec --write`` and tested to be current (``stale_texts``).

Keys whose values are objects (a population, a schedule, an impairment config) have the kind
``"any"``: the spec documents them and the env reads them with the readers of
``idmts_env.config``.
"""

from __future__ import annotations

import argparse
import copy
import importlib
import re
import sys
import textwrap
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..config import check_keys, hard_braking_threshold, integer, number
from ..distraction import DEFAULT_TASKS
from ..safety import HARD_BRAKING

KINDS = ("float", "int", "bool", "choice", "any")
"""Kinds of key: a finite float, an integer, a bool, one of ``choices``, or any object."""


@dataclass(frozen=True)
class Key:
    """One config key of an environment.

    Parameters
    ----------
    name : str
        The key.
    default : Any
        Its default (copied for every new config).
    doc : str
        One line: what it sets.
    unit : str
        Unit of a number ("" for none), e.g. ``"m/s2"``.
    kind : {"float", "int", "bool", "choice", "any"}
        What ``EnvSpec.check`` accepts.
    low, high : float or None
        Bounds of a number (None: unbounded).
    strict : bool
        Exclude ``low`` itself.
    choices : tuple
        The allowed values of a ``"choice"`` key.
    nullable : bool
        None is allowed too (a number or choice that may be unset).
    values : str
        The allowed values in words, for an ``"any"`` key (checked by the env).
    reader : callable or None
        ``reader(config, name) -> value`` checks a number in place of ``low``/``high`` (which
        then only document it), for a check with a message of its own.
    """

    name: str
    default: Any
    doc: str
    unit: str = ""
    kind: str = "float"
    low: float | None = None
    high: float | None = None
    strict: bool = False
    choices: tuple = ()
    nullable: bool = False
    values: str = ""
    reader: Callable[[Mapping[str, Any], str], Any] | None = None

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"Key {self.name!r}: kind must be one of {KINDS}, got {self.kind!r}")
        if self.kind == "choice" and not self.choices:
            raise ValueError(f"Key {self.name!r}: a 'choice' key needs choices")
        if self.kind == "int" and self.low is None:
            raise ValueError(f"Key {self.name!r}: an 'int' key needs its lowest value")

    def check(self, config: Mapping[str, Any]) -> Any:
        """Read and check this key of ``config``.

        Parameters
        ----------
        config : Mapping
            The merged configuration.

        Returns
        -------
        Any
            The value: a float for ``"float"``, an int for ``"int"``, else as given.

        Raises
        ------
        ValueError
            For a value of the wrong kind or out of range, naming the key.
        """
        val = config[self.name]
        if val is None and self.nullable:
            return None
        if self.reader is not None:
            return self.reader(config, self.name)
        if self.kind == "float":
            return number(config, self.name, self.low, self.high, self.strict)
        if self.kind == "int":
            out = integer(config, self.name, int(self.low))
            if self.high is not None and out > self.high:
                raise ValueError(f"config[{self.name!r}] must be at most {self.high:g}, got "
                                 f"{out}")
            return out
        if self.kind == "bool":
            if not isinstance(val, bool):
                raise ValueError(f"config[{self.name!r}] must be a bool, got {val!r}")
            return val
        if self.kind == "choice" and val not in self.choices:
            raise ValueError(f"config[{self.name!r}] must be one of {list(self.choices)}, got "
                             f"{val!r}")
        return val

    @property
    def allowed(self) -> str:
        """The allowed values in words, e.g. ``"> 0"``, ``"[0, 1]"``, ``"ring | road"``."""
        if self.kind == "choice":
            text = " \\| ".join(_show(c) for c in self.choices)
        elif self.kind == "bool":
            text = "true \\| false"
        elif self.kind in ("float", "int"):
            low, high = self.low, self.high
            word = "integer" if self.kind == "int" else "number"
            if low is not None and high is not None:
                text = f"{'(' if self.strict else '['}{low:g}, {high:g}]"
                text = f"{word} in {text}" if self.kind == "int" else text
            elif low is not None:
                text = f"{'>' if self.strict else '>='} {low:g}"
                text = f"integer {text}" if self.kind == "int" else text
            elif high is not None:
                text = f"<= {high:g}"
            else:
                text = "any finite" if self.kind == "float" else "integer"
        else:
            return self.values
        return text + (" or null" if self.nullable else "")


def _show(value: Any) -> str:
    """A value as YAML writes it (null, true, 0.1, ring, [a, b], {k: v})."""
    import yaml

    text = yaml.safe_dump(value, default_flow_style=True, width=10**6, sort_keys=False)
    text = text.strip()
    return text[:-4].strip() if text.endswith("...") else text


@dataclass(frozen=True)
class EnvSpec:
    """The config keys of one environment id.

    Parameters
    ----------
    env_id : str
        The registered id, e.g. ``"idmts/platoon-v1"``.
    summary : str
        One line: what the agent does (the defaults file's header).
    keys : tuple of Key
        The env's own keys, in the order of its documentation.
    base : callable or None
        Returns the config of an environment this one extends (highway-env's
        ``HighwayEnv.default_config``); its keys are allowed too, with their defaults unless a
        ``Key`` redeclares them.
    yaml_name : str
        File name of the defaults under ``configs/envs/``.
    """

    env_id: str
    summary: str
    keys: tuple[Key, ...]
    base: Callable[[], dict[str, Any]] | None = None
    yaml_name: str = ""
    _index: dict[str, Key] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names = [k.name for k in self.keys]
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"{self.env_id}: keys declared twice: {dup}")
        self._index.update({k.name: k for k in self.keys})

    def __getitem__(self, name: str) -> Key:
        return self._index[name]

    def defaults(self) -> dict[str, Any]:
        """A fresh dict of every allowed key and its default."""
        out = self.base() if self.base is not None else {}
        out.update({k.name: copy.deepcopy(k.default) for k in self.keys})
        return out

    def merge(self, owner: str, *sources: Mapping[str, Any] | None) -> dict[str, Any]:
        """The defaults with ``sources`` merged over them in order, unknown keys rejected.

        Parameters
        ----------
        owner : str
            The env's class name, for messages.
        *sources : Mapping or None
            Configs (a ``config`` argument, keyword arguments).

        Returns
        -------
        dict
            The merged config (not checked yet: see ``check``).

        Raises
        ------
        ValueError
            For an unknown key (all named) or a source that is not a mapping.
        """
        cfg = self.defaults()
        for source in sources:
            check_keys(source, cfg, owner)
            if source:
                cfg.update(source)
        return cfg

    def check(self, config: Mapping[str, Any]) -> dict[str, Any]:
        """Check every declared key of ``config``.

        Parameters
        ----------
        config : Mapping
            The merged config.

        Returns
        -------
        dict
            Key -> checked value (floats and ints converted).

        Raises
        ------
        ValueError
            For the first invalid value, naming its key.
        """
        return {k.name: k.check(config) for k in self.keys}

    # -- the texts derived from the spec -------------------------------------------------------
    def key_list(self, width: int = 92) -> str:
        """The keys as a Markdown list for the env's docstring (wrapped at ``width``)."""
        lines = []
        for k in self.keys:
            default = _show(k.default)
            bits = [default if len(default) <= 40 else "see default_config()"]
            bits += [k.unit] if k.unit else []
            text = f"- `{k.name}` ({' '.join(bits)}"
            text += f"; {k.allowed.replace(chr(92), '')})" if k.allowed else ")"
            lines.append(textwrap.fill(f"{text}: {k.doc}", width, subsequent_indent="  "))
        if self.base is not None:
            lines.append("- every other key of highway-env's `highway-v0`, with its default.")
        return "\n".join(lines)

    def key_table(self) -> str:
        """The keys as a Markdown table for the env's guide page."""
        rows = ["| key | default | unit | allowed | meaning |", "|---|---|---|---|---|"]
        for k in self.keys:
            default = _show(k.default)
            default = f"`{default}`" if len(default) <= 40 else "see `configs/envs/`"
            rows.append(f"| `{k.name}` | {default} | {k.unit} | {k.allowed} | "
                        f"{k.doc.replace('|', chr(92) + '|')} |")
        if self.base is not None:
            rows.append("| every other key of highway-env's `highway-v0` | highway-env's | | | "
                        "see highway-env's documentation |")
        return "\n".join(rows)

    def yaml_text(self) -> str:
        """The defaults file: every declared key with its default and a comment."""
        head = textwrap.wrap(
            f"{self.env_id}: {self.summary} Written by `python -m idmts_env.envs.spec --write` "
            f"from the env's spec: these are the defaults. Every key is optional; "
            f"gym.make({self.env_id!r}, config=...) rejects unknown keys by name."
            + (" Every other key of highway-env's highway-v0 keeps highway-env's default."
               if self.base is not None else ""), 98)
        lines = [(f"{k.name}: {_show(k.default)}", f"{k.unit}; {k.doc}" if k.unit else k.doc)
                 for k in self.keys]
        col = min(max(len(line) for line, _ in lines if len(line) <= 30) + 2, 32)
        body = []
        for line, comment in lines:
            if len(line) > col - 2:
                body.append(f"# {line.split(':')[0]}: {comment}")
                body.append(line)
                continue
            wrapped = textwrap.wrap(comment, 98 - col) or [""]
            body.append(f"{line:<{col}}# {wrapped[0]}")
            body.extend(f"{'':<{col}}# {more}" for more in wrapped[1:])
        return "\n".join([f"# {h}" for h in head] + body) + "\n"


HARD_BRAKING_KEY = Key("hard_braking", HARD_BRAKING, "an applied acceleration below this is a "
                       "hard-braking event", "m/s2", high=0.0, reader=hard_braking_threshold)
"""The hard-braking threshold, one sign in every env (an acceleration <= 0)."""

IMPAIRMENT_KEY = Key("impairment", None, "how the schedule's task kinds impair perception "
                     "(impairment_from_config): null off, \"default\" per task kind, or a "
                     "mapping", kind="any", values="null, \"default\" or mapping")
"""How the traffic's tasks impair its drivers, read the same way by every highway env."""


def task_keys(task_rate: float, max_pending_high: int | None = None) -> tuple[Key, ...]:
    """The keys of a secondary-task queue (``idmts_env.distraction.TaskQueue``).

    Parameters
    ----------
    task_rate : float
        Default arrival rate (1/s).
    max_pending_high : int or None
        Largest queue the env supports (None: any).

    Returns
    -------
    tuple of Key
        ``tasks``, ``task_rate``, ``max_pending`` and ``max_wait``.
    """
    return (
        Key("tasks", [dict(t) for t in DEFAULT_TASKS], "task kinds (name, demand in units of "
            "task capacity, mean_duration and sd_duration in s of a lognormal, share of the "
            "arrivals); default a phone call (0.3, 20 +- 10 s) and a message (0.5, 5 +- 2 s), "
            "half each", kind="any", values="list of mappings"),
        Key("task_rate", task_rate, "Poisson arrival rate of tasks", "1/s", low=0.0),
        Key("max_pending", 3, "tasks waiting at most (an arrival at a full queue expires)",
            kind="int", low=1, high=max_pending_high),
        Key("max_wait", 30.0, "waiting time after which a pending task expires", "s", low=0.0,
            strict=True),
    )


# -- writing and checking the derived texts ------------------------------------------------------
GUIDES: dict[str, str] = {"idmts/workload-v0": "docs/guide/workload.md",
                          "idmts/workload-v1": "docs/guide/workload.md",
                          "idmts/highway-fast-v0": "docs/guide/highway_fast.md"}
"""Guide page of an env when it is not ``docs/guide/environments.md``."""


def all_specs() -> list[tuple[EnvSpec, type]]:
    """The spec of every registered id (``ENV_IDS``) with its class (``config_spec``)."""
    from ..registration import ENV_IDS

    out = []
    for entry in ENV_IDS.values():
        module, name = entry.split(":")
        cls = getattr(importlib.import_module(module), name)
        out.append((cls.config_spec, cls))
    return out


def _block(marker: str, body: str, indent: str = "") -> str:
    return (f"{indent}<!-- keys {marker} -->\n"
            + "".join(f"{indent}{line}\n" if line else "\n" for line in body.splitlines())
            + f"{indent}<!-- /keys -->")


def _replace(text: str, marker: str, body: str, where: str) -> str:
    pat = re.compile(rf"^([ \t]*)<!-- keys {re.escape(marker)} -->\n.*?^[ \t]*<!-- /keys -->",
                     re.S | re.M)
    match = pat.search(text)
    if match is None:
        raise ValueError(f"{where}: no '<!-- keys {marker} -->' ... '<!-- /keys -->' block")
    return text[:match.start()] + _block(marker, body, match.group(1)) + text[match.end():]


def _targets(root: Path) -> Iterable[tuple[Path, Callable[[str], str]]]:
    """(file, function from its text to the text it should have) for every derived text."""
    for spec, cls in all_specs():
        src = Path(sys.modules[cls.__module__].__file__)
        yield src, (lambda t, s=spec, c=cls: _replace(t, s.env_id, s.key_list(),
                                                      f"{c.__name__}'s docstring"))
        guide = root / GUIDES.get(spec.env_id, "docs/guide/environments.md")
        yield guide, (lambda t, s=spec, g=guide: _replace(t, s.env_id, s.key_table(), str(g)))
        if spec.yaml_name:
            yield root / "configs" / "envs" / spec.yaml_name, (lambda t, s=spec: s.yaml_text())


def stale_texts(root: Path, write: bool = False) -> list[str]:
    """The derived texts that differ from what the specs give, optionally rewritten.

    Parameters
    ----------
    root : Path
        The repository (holding ``docs/`` and ``configs/``).
    write : bool
        Rewrite the stale ones.

    Returns
    -------
    list of str
        The files that were (or, with ``write``, had been) out of date.
    """
    texts: dict[Path, str] = {}
    stale = []
    for path, fix in _targets(root):
        old = texts.get(path, path.read_text() if path.exists() else "")
        texts[path] = fix(old)
    for path, new in texts.items():
        if (path.read_text() if path.exists() else "") != new:
            stale.append(str(path))
            if write:
                path.write_text(new)
    return stale


def main(argv: list[str] | None = None) -> int:
    """``python -m idmts_env.envs.spec [--write]``: list (or rewrite) stale derived texts."""
    ap = argparse.ArgumentParser(prog="python -m idmts_env.envs.spec", description=__doc__)
    ap.add_argument("--write", action="store_true", help="rewrite the stale texts")
    ap.add_argument("--root", default=".", help="repository root (default: .)")
    args = ap.parse_args(argv)
    stale = stale_texts(Path(args.root), write=args.write)
    for path in stale:
        print(("rewrote " if args.write else "stale: ") + path)
    return 1 if stale and not args.write else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

__all__ = ["HARD_BRAKING_KEY", "IMPAIRMENT_KEY", "KINDS", "EnvSpec", "Key", "all_specs",
           "stale_texts", "task_keys"]
