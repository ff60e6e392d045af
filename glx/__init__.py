"""glx: actively learning GP models of dynamical systems (Tang et al., 2022).

``glx.load_run(run_dir)`` reads a finished run back (see ``glx.rundir``); the
packages ``glx.systems``, ``glx.models``, ``glx.planning``, ``glx.methods`` and
``glx.evaluation`` hold the components, ``glx.run`` the loop.
"""

from glx.config import register as _register_schema

_register_schema()

__all__ = ["load_run"]


def __getattr__(name: str):
    # imported on first use: `import glx` stays light for the command line
    if name == "load_run":
        from glx.rundir import load_run

        return load_run
    raise AttributeError(f"module 'glx' has no attribute {name!r}")
