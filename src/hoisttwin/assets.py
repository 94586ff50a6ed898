"""Where the MJCF files are: shipped inside the package as ``hoisttwin/models``.

The repository keeps one copy, the top-level ``models/`` folder; ``pyproject.toml`` maps it to
``hoisttwin/models`` in the wheel (``package-dir``), so a wheel carries the files inside the
package and a source checkout or editable install reads the repository folder.
``HOISTTWIN_MODELS`` points at another folder (for trying an edited MJCF without reinstalling).
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

__all__ = ["models_dir", "model_file", "MECHANISM_FILE", "SCENE_FILE"]

#: The mechanism (bodies, joints, actuators; no physics numbers: they come from the parameters).
MECHANISM_FILE = "hoist.xml"
#: The world around it: shaft, landings, pit, lights, cameras; includes the mechanism.
SCENE_FILE = "scene.xml"


def models_dir() -> Path:
    """Folder holding ``hoist.xml`` and ``scene.xml`` (``HOISTTWIN_MODELS`` overrides it).

    In a wheel the files sit in the package (``hoisttwin/models/``); in a source checkout or an
    editable install they are the repository's ``models/`` folder, two levels above this file.
    """
    override = os.environ.get("HOISTTWIN_MODELS")
    if override:
        return Path(override)
    shipped = Path(str(resources.files("hoisttwin"))) / "models"
    if (shipped / MECHANISM_FILE).is_file():
        return shipped
    return Path(__file__).resolve().parents[2] / "models"


def model_file(name: str) -> Path:
    """Path of one model file, e.g. ``model_file("hoist.xml")``."""
    return models_dir() / name
