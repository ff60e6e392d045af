"""glx's Hydra configs, installed as the package ``glx.conf`` (see pyproject.toml)."""
