"""The resolved study: :class:`Study`, a validated grid of run configs (what ``study.json``
holds), and :func:`train_kwargs`, the ``train()`` call a run config stands for."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from ..algorithms import canonical
from ..defaults import RULE
from ..maps import LakeMap
from ..model import REWARD_SCHEMES
from ..schedules import Schedule, number_label
from .ids import DEFAULT_SETTING, SETTING, digest, run_id, without_setting

__all__ = ["Study", "train_kwargs", "train_line", "TRACES", "TARGETS", "STUDY_FORMAT"]

#: What the store keeps of a run's per-episode trace; the first is the default.
TRACES = ("binned", "full")
#: What a study's report compares it with (the ``target`` key; the last is the default): the
#: ME5406 report's Tables 1-6, or nothing. ``frozenlab report --target`` overrides it.
TARGETS = ("report", "none")
#: The format of ``study.json``: ``/2`` since runs are stored in batched Parquet files (``/1``
#: kept one file per run; the store refuses such a directory).
STUDY_FORMAT = "frozenlab.study/2"
#: The keys of a run config that label it and are no argument of ``train()``.
_LABELS = ("lake", "environment", "map", SETTING)


def train_kwargs(config: dict) -> dict:
    """``frozenlab.train`` keyword arguments of a resolved run config (``env`` is the lake;
    the labels ``lake``, ``environment`` and ``setting`` are dropped)."""
    kw = {k: v for k, v in config.items() if k not in _LABELS}
    kw["env"] = LakeMap.parse(config["map"])
    if isinstance(kw["rewards"], list):
        kw["rewards"] = tuple(kw["rewards"])
    kw["alpha"] = dict(kw["alpha"])
    kw["epsilon"] = dict(kw["epsilon"])
    return kw


def train_line(config: dict) -> str:
    """The one ``frozenlab train`` command line that computes the run of ``config`` bit for
    bit: a resolved run config with its seed (a study's, or a :class:`~frozenlab.TrainingResult`'s
    ``config``). Every value is written out, none left to a default, so the line gives the
    same run whatever the defaults become; the map is its :attr:`~frozenlab.LakeMap.spelling`
    (a built-in name, or its rows joined by ``/``)."""
    rewards = config["rewards"]
    if not isinstance(rewards, str):
        triple = tuple(float(v) for v in rewards)
        named = [k for k, v in REWARD_SCHEMES.items() if tuple(map(float, v)) == triple]
        rewards = named[0] if named else ",".join(number_label(v) for v in triple)
    words = ["frozenlab", "train", "-a", config["algorithm"].replace("_", "-"),
             f"--map={LakeMap.parse(config['map']).spelling}",
             f"--episodes={config['episodes']}", f"--seed={config['seed']}",
             f"--rewards={rewards}", f"--actions={config['actions']}"]
    if config["slip"]:
        words.append(f"--slip={number_label(config['slip'])}")
    words += [f"--gamma={number_label(config['gamma'])}",
              f"--alpha={Schedule.coerce(config['alpha'], 'alpha').label()}",
              f"--epsilon={Schedule.coerce(config['epsilon'], 'epsilon').label()}",
              f"--q-init={number_label(config['q_init'])}"]
    if config["max_steps"] is None:
        words += ["--max-steps=none", f"--step-cap={config['step_cap']}"]
    else:
        words.append(f"--max-steps={config['max_steps']}")
    if config["algorithm"] == "mc":
        words.append("--first-visit" if config["first_visit"] else "--every-visit")
        words.append("--learn-truncated" if config["learn_truncated"] else "--skip-truncated")
    if config["slip"] and config["check_every"] is not None:
        words.append(f"--check-every={config['check_every']}")
    return " ".join(words)


@dataclass(frozen=True)
class Study:
    """A validated study: its lakes, environments, algorithms, seeds and one config per cell
    (lake × environment × algorithm × setting); :attr:`runs` adds the seeds.

    ``settings`` has one entry per (lake, algorithm), in the order lake, algorithm::

        {"lake": "4x4", "algorithm": "sarsa", "axes": ["alpha", "gamma"],
         "settings": [{"setting": "alpha=0.1,gamma=0.9", "values": {"alpha": 0.1, "gamma": 0.9},
                       "labels": {"alpha": "0.1", "gamma": "0.9"}}, ...]}

    (``values`` as the file wrote them, e.g. a schedule table with ``"50%"``; the resolved
    values are in the cells). With no axis the one setting is ``"default"`` with empty values.
    ``traces`` is ``"binned"`` or ``"full"``, a storage option that is in no run config."""

    name: str
    description: str
    seeds: tuple[int, ...]
    algorithms: tuple[str, ...]
    lakes: tuple[dict, ...]          # {"name", "map" (rows), "source", "episodes", "max_steps"
                                     # (a list if an axis; "none": no step limit), "step_cap"
                                     # (only with a "none"), "random" (random lakes only)}
    environments: tuple[dict, ...]   # {"name", "rewards", "actions", "slip"}
    cells: tuple[dict, ...]          # run configs without "seed", in grid order
    settings: tuple[dict, ...] = ()  # per (lake, algorithm): its axes and settings
    traces: str = TRACES[0]
    #: ``TARGETS``' report or none; None in a ``study.json`` written before studies had one.
    target: str | None = TARGETS[-1]
    #: The rule of :data:`frozenlab.defaults.DEFAULTS` that filled what the file left out (its
    #: ``defaults`` key); in no run config, as the values it filled are.
    defaults: int = field(default=RULE, compare=False)
    source_text: str = field(default="", repr=False, compare=False)
    source_path: str | None = field(default=None, compare=False)

    @property
    def fingerprint(self) -> str:
        """Hash of everything but the seeds (and the setting labels and ``traces``): a results
        directory accepts a rerun with other seeds of the same study (it grows), and refuses
        any other study."""
        return digest({"name": self.name, "cells": [without_setting(c) for c in self.cells]})

    @property
    def runs(self) -> list[dict]:
        """Every run's resolved config (``cells`` × ``seeds``), seeds innermost."""
        return [{**cell, "seed": seed} for cell in self.cells for seed in self.seeds]

    def settings_of(self, lake: str, algorithm: str) -> list[dict]:
        """The settings of (``lake``, ``algorithm``) in grid order (see the class docstring)."""
        algorithm = canonical(algorithm)
        for entry in self.settings:
            if entry["lake"] == lake and entry["algorithm"] == algorithm:
                return list(entry["settings"])
        raise KeyError(f"no lake {lake!r} with algorithm {algorithm!r} in study {self.name!r}")

    def with_seeds(self, seeds) -> Study:
        seeds = tuple(sorted(set(int(s) for s in seeds)))
        return dataclasses.replace(self, seeds=seeds)

    def to_dict(self) -> dict:
        """The resolved study as stored in ``study.json`` (plus its fingerprint and run ids)."""
        runs = self.runs
        return {"format": STUDY_FORMAT, "name": self.name,
                "description": self.description, "fingerprint": self.fingerprint,
                "traces": self.traces, "target": self.target,
                "seeds": list(self.seeds), "algorithms": list(self.algorithms),
                "lakes": [dict(x) for x in self.lakes],
                "environments": [dict(x) for x in self.environments],
                "cells": [dict(c) for c in self.cells],
                "settings": [dict(s) for s in self.settings],
                "runs": [{"run_id": run_id(r), **r} for r in runs]}

    @classmethod
    def from_dict(cls, data: dict) -> Study:
        """The study of a ``study.json``; one written before settings existed gets the setting
        ``"default"`` in every cell (it had no grid axes)."""
        cells = tuple(c if SETTING in c else {**c, SETTING: DEFAULT_SETTING}
                      for c in data["cells"])
        settings = data.get("settings")
        if settings is None:
            settings = _settings_from_cells(cells)
        return cls(data["name"], data.get("description", ""), tuple(data["seeds"]),
                   tuple(data["algorithms"]), tuple(data["lakes"]), tuple(data["environments"]),
                   cells, tuple(settings), data.get("traces", TRACES[0]), data.get("target"))


def _settings_from_cells(cells) -> list[dict]:
    """Settings (ids only) recovered from cells, for a ``study.json`` that does not list them."""
    out: dict[tuple[str, str], dict] = {}
    for c in cells:
        entry = out.setdefault((c["lake"], c["algorithm"]), {
            "lake": c["lake"], "algorithm": c["algorithm"], "axes": [], "settings": []})
        if all(s["setting"] != c[SETTING] for s in entry["settings"]):
            entry["settings"].append({"setting": c[SETTING], "values": {}, "labels": {}})
    return list(out.values())
