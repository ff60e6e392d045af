"""glx from Python: compose a run's config the way ``python -m glx`` does."""

from __future__ import annotations

from collections.abc import Sequence

from omegaconf import DictConfig


def compose(overrides: Sequence[str] = ()) -> DictConfig:
    """The config ``python -m glx <overrides>`` would run, composed from glx's ``conf/``.

    Example::

        cfg = glx.compose(["system=reacher3", "method=iglob", "seed=3"])

    Args:
        overrides: Hydra overrides, as on the command line.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_module
    from hydra.core.global_hydra import GlobalHydra

    if GlobalHydra.instance().is_initialized():  # e.g. inside a Hydra app or a test
        return hydra_compose(config_name="config", overrides=list(overrides))
    with initialize_config_module(config_module="glx.conf", version_base="1.3"):
        return hydra_compose(config_name="config", overrides=list(overrides))
