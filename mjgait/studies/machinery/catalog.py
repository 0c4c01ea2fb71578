"""The study files shipped with the package, by name (``crouch``, ``pushoff_x_crouch``, ...)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from mjgait.infra.resources import sweeps_dir
from mjgait.studies.machinery.files import Study, StudyError, load_study

__all__ = ["StudyEntry", "shipped_studies", "resolve_study_path", "find_study"]


@dataclass(frozen=True)
class StudyEntry:
    """One shipped study: its name, title, kind, file and ``figure``: the label of the paper's figure
    that the study's figure reproduces, which its file name carries (``fig<figure>_<name>.<fmt>``,
    :func:`mjgait.studies.machinery.figures.plot_study`); empty for any other study, whose figure
    is ``<name>.<fmt>``. Only sweep and grid studies may have one
    (:func:`~mjgait.studies.machinery.files.parse_study`)."""

    name: str
    title: str
    figure: str
    kind: str
    path: Path


def shipped_studies() -> list[StudyEntry]:
    """Every study file in the package's ``sweeps/`` folder, sorted by name."""
    out = []
    for path in sorted(sweeps_dir().glob("*.toml")):
        st = load_study(path)
        out.append(StudyEntry(st.name, st.title, st.figure, st.kind, path))
    return out


def resolve_study_path(name_or_path: str | Path) -> Path:
    """A study file's path: ``name_or_path`` itself when that file exists, else the shipped
    study of that name. Raises :class:`StudyError` naming the shipped studies otherwise."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    shipped = sweeps_dir() / f"{name_or_path}.toml"
    if p.suffix == "" and shipped.is_file():
        return shipped
    names = ", ".join(e.path.stem for e in shipped_studies())
    raise StudyError(f"{name_or_path}: no such study file, and no shipped study of that name (shipped: {names})")


def find_study(name_or_path: str | Path) -> Study:
    """Load a study by file path or by the name of a shipped study."""
    return load_study(resolve_study_path(name_or_path))
