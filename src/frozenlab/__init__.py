"""frozenlab: a fast, rigorous lab for tabular reinforcement learning on the Frozen Lake."""

from __future__ import annotations

from .maps import LakeMap, MapError
from .model import TabularModel

__version__ = "0.1.0"

__all__ = ["LakeMap", "MapError", "TabularModel", "__version__"]


def _register_optional():
    """Names from modules that may be absent while the package is being built up."""
    import importlib

    g = globals()
    for module, names in (
        ("env", ("FrozenLakeEnv",)),
        ("training", ("train", "TrainingResult")),
        ("planning", ("value_iteration", "evaluate_policy")),
        ("study.store", ("load_results",)),
    ):
        try:
            mod = importlib.import_module(f"{__name__}.{module}")
        except ModuleNotFoundError as exc:
            target = f"{__name__}.{module}"
            if exc.name is None or not target.startswith(exc.name):
                raise
            continue
        for name in names:
            g[name] = getattr(mod, name)
            __all__.append(name)
    env = g.get("FrozenLakeEnv")
    if env is not None:
        from .env import register_envs

        register_envs()


_register_optional()
