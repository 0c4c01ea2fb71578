"""Where the package's data files are: the MJCF walker (``models/``) and the study files (``sweeps/``).

In a source checkout they are the repository's top-level ``models/`` and ``sweeps/``;
an installed wheel carries them as package data (``mjgait/data/models``,
``mjgait/data/sweeps``), found through :mod:`importlib.resources`.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

__all__ = ["models_dir", "sweeps_dir"]


def _data_dir(name: str) -> Path:
    packaged = resources.files("mjgait") / "data" / name
    if packaged.is_dir():
        return Path(str(packaged))
    checkout = Path(__file__).resolve().parents[2] / name
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError(f"mjgait's {name}/ folder is missing: neither {packaged} nor {checkout} exists "
                            "(a broken installation: reinstall mjgait)")


def models_dir() -> Path:
    """The folder holding ``scene.xml`` and ``walker.xml``."""
    return _data_dir("models")


def sweeps_dir() -> Path:
    """The folder holding the study files (``*.toml``)."""
    return _data_dir("sweeps")
