"""What the recipes under ``recipes/`` share: config schemas, run directories, PPO, validation.

Installed with the project (``pip install -e ".[recipes]"``), so each recipe script imports it
by name. Importing it registers the recipes' schemas in Hydra's ConfigStore (:mod:`.config`).
"""
from . import config  # noqa: F401  (registers the schemas)
