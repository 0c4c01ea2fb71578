"""Build step: ship the repository's models/ and sweeps/ inside the wheel as mjgait/data/.

Everything else is in pyproject.toml. In a source checkout (and an editable install)
mjgait finds the top-level folders directly (mjgait/resources.py).
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

ROOT = Path(__file__).resolve().parent
DATA = {"models": ("*.xml", "*.md"), "sweeps": ("*.toml",)}


class BuildPyWithData(build_py):
    def run(self) -> None:
        super().run()
        if self.editable_mode:
            return
        for folder, patterns in DATA.items():
            dest = Path(self.build_lib) / "mjgait" / "data" / folder
            dest.mkdir(parents=True, exist_ok=True)
            for pattern in patterns:
                for src in sorted((ROOT / folder).glob(pattern)):
                    shutil.copy2(src, dest / src.name)


setup(cmdclass={"build_py": BuildPyWithData})
