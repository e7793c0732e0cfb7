"""frozenlab: a fast, rigorous lab for tabular reinforcement learning on the Frozen Lake.

Importing the package registers its Gymnasium environments (``frozenlab/FrozenLake-v0`` and
variants). No kernel is compiled at import: numba compiles (or loads from its cache) each
learner's kernel on its first call.
"""

from importlib.metadata import version as _installed_version

from .env import FrozenLakeEnv, register_envs
from .maps import LakeMap, MapError
from .model import TabularModel
from .planning import evaluate_policy, value_iteration
from .study.store import load_results
from .training import TrainingResult, train

__version__ = _installed_version("frozenlab")  # pyproject.toml's, as installed
del _installed_version

__all__ = [
    "FrozenLakeEnv",
    "LakeMap",
    "MapError",
    "TabularModel",
    "TrainingResult",
    "evaluate_policy",
    "load_results",
    "train",
    "value_iteration",
    "__version__",
]

register_envs()
