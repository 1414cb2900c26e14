"""Bring your own learner (docs/gymnasium.md): the apartment as a Gymnasium environment
(``psl_repro/Apartment-v0``, :class:`ApartmentEnv`, needs the ``gymnasium`` extra) and any
policy judged like PSL (:func:`evaluate`, :class:`PSLPolicy`). The demonstrations as a
Minari dataset: ``psl_repro.demos.dataset``.

Importing this package registers ``psl_repro/Apartment-v0`` when Gymnasium is installed.
"""

from __future__ import annotations

from psl_repro.envs.evaluate import evaluate, load_policy
from psl_repro.errors import UsageError
from psl_repro.trials.runner import PSLPolicy

ENV_ID = "psl_repro/Apartment-v0"
EXTRA = "gymnasium"  # pip install "psl_repro[gymnasium]": gymnasium and minari

__all__ = ["ENV_ID", "ApartmentEnv", "PSLPolicy", "evaluate", "load_policy", "register", "require"]


def require(module: str, what: str):
    """Import an optional dependency, or a UsageError (exit 2) saying what to install."""
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise UsageError(f"{what}: needs {module}; pip install \"psl_repro[{EXTRA}]\" "
                         f"(or pip install {module})") from None


def register() -> bool:
    """Register ``psl_repro/Apartment-v0`` with Gymnasium (False: Gymnasium is not installed)."""
    try:
        import gymnasium
    except ImportError:
        return False
    if ENV_ID not in gymnasium.registry:
        gymnasium.register(id=ENV_ID, entry_point="psl_repro.envs.apartment:ApartmentEnv")
    return True


def __getattr__(name: str):
    if name == "ApartmentEnv":
        require("gymnasium", "psl_repro.envs.ApartmentEnv")
        from psl_repro.envs.apartment import ApartmentEnv

        return ApartmentEnv
    raise AttributeError(name)


register()
