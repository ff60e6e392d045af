"""glx: actively learning GP models of dynamical systems (Tang et al., 2022).

``glx.experiment(overrides)`` runs an experiment from Python and returns a ``glx.Run``
(records, run dir, system, model, config); ``glx.resume(run_dir, n_iter)`` continues
one; ``glx.compose(overrides)`` builds the config ``python -m glx`` would run and
``glx.check(overrides)`` also builds its components, raising what the run would refuse;
``glx.load_run(run_dir)`` reads a finished run back (see ``glx.outputs``); the
packages ``glx.systems``, ``glx.models``, ``glx.planning``, ``glx.methods`` and
``glx.evaluation`` hold the components, ``glx.run`` the loop.
"""

from glx.config import register as _register_schema

_register_schema()

__all__ = ["Run", "check", "compose", "experiment", "load_run", "resume"]
_API = {"compose": "glx.api", "check": "glx.api", "experiment": "glx.api", "resume": "glx.api",
        "Run": "glx.api", "load_run": "glx.outputs"}


def __getattr__(name: str):
    # imported on first use: `import glx` stays light for the command line
    if name in _API:
        import importlib

        return getattr(importlib.import_module(_API[name]), name)
    raise AttributeError(f"module 'glx' has no attribute {name!r}")
