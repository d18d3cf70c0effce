"""The shape of a study file: which tables and keys exist, their types and defaults.

These pydantic models check only the structure (unknown keys, types, required keys, simple
ranges). What depends on the backend -- its parameters, scenario keys and options -- and on the
UQ layer -- distributions and method settings -- is checked by :mod:`uqmob.study.loader`.
"""

from __future__ import annotations

import hashlib
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

METHOD_KINDS = ("monte-carlo", "latin-hypercube", "pce", "sobol-sampling", "kriging")
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"


class _Section(BaseModel):
    # strict: TOML already has types, so "500" must not silently become 500
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True)


class StudySection(_Section):
    """``[study]``: what the study is called, which backend runs it and the random seed."""

    name: str = Field(pattern=NAME_PATTERN, description="study name (letters, digits, _ . -)")
    backend: str = Field(description="a backend name from `uqmob backends`")
    seed: int = Field(ge=0, description="seed of every random design")
    description: str = ""


class MethodSection(BaseModel):
    """One ``[[methods]]`` entry: a UQ method and its settings.

    The settings (every key but ``name`` and ``kind``) are checked by the UQ layer itself
    (:func:`uqmob.methods.resolve_settings`), so they are documented and validated in one place.
    """

    model_config = ConfigDict(extra="allow", strict=True, frozen=True)

    name: str = Field(pattern=NAME_PATTERN)
    kind: Literal["monte-carlo", "latin-hypercube", "pce", "sobol-sampling", "kriging"]
    seed: int | None = Field(default=None, ge=0, description="seed of this method's design")

    def settings(self) -> dict[str, Any]:
        """The settings given in the file, for :func:`uqmob.methods.make_method`."""
        return dict(self.model_extra or {})

    def design_seed(self, study_seed: int) -> int:
        """This method's own ``seed``, else one derived from the study seed and the method's name.

        Deriving it from the name gives every method an independent design (two methods of the
        same kind and size no longer run the same points) that stays the same when methods are
        added, removed or reordered.

        Examples
        --------
        >>> mc = MethodSection(name="mc", kind="monte-carlo")
        >>> mc2 = MethodSection(name="mc2", kind="monte-carlo")
        >>> mc.design_seed(1) == mc.design_seed(1) != mc2.design_seed(1)
        True
        >>> MethodSection(name="mc", kind="monte-carlo", seed=5).design_seed(1)
        5
        """
        if self.seed is not None:
            return self.seed
        digest = hashlib.sha256(f"{study_seed}\x00{self.name}".encode()).digest()
        return int.from_bytes(digest[:8], "little") >> 1


class AnalysisSection(_Section):
    """``[analysis]``: what to report and how."""

    ellipse_probabilities: list[Annotated[float, Field(gt=0.0, lt=1.0)]] = Field(
        default_factory=lambda: [0.68, 0.95], min_length=1
    )
    outputs: list[str] | None = Field(default=None, min_length=1)
    wheel: str | None = None
    measured_path: str | None = None


class StudyFile(_Section):
    """A whole study file."""

    study: StudySection
    backend: dict[str, Any] = Field(default_factory=dict)
    scenario: dict[str, Any] = Field(default_factory=dict)
    parameters: dict[str, dict[str, Any]] = Field(min_length=1)
    methods: list[MethodSection] = Field(min_length=1)
    analysis: AnalysisSection = Field(default_factory=AnalysisSection)
    #: ``[calibration]``: checked by :func:`uqmob.calibration.calibration_settings` (``uqmob calibrate``).
    calibration: dict[str, Any] = Field(default_factory=dict)
