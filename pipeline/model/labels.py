"""A text column held as codes into a few names (no numba, no pandas: read by the writers
of results as well as by the model)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Labels"]


@dataclass(frozen=True)
class Labels:
    """A text column held as codes into its names (a case's status among a few): the
    names are made into one string per row only where a table of text needs them.

    Attributes
    ----------
    codes : int64, one per row: the row's index into ``names``.
    names : the distinct texts.
    """

    codes: np.ndarray
    names: tuple[str, ...]

    def __len__(self) -> int:
        return len(self.codes)

    def text(self) -> np.ndarray:
        """The column as an object array of str, one per row."""
        return np.asarray(self.names, dtype=object)[self.codes]

    def equals(self, name: str) -> np.ndarray:
        """Rows whose text is ``name`` (bool)."""
        return self.codes == self.names.index(name) if name in self.names \
            else np.zeros(len(self.codes), dtype=bool)

    def counts(self) -> dict[str, int]:
        """Rows of each name that occurs, by name in sorted order."""
        found = np.bincount(self.codes, minlength=len(self.names))
        return dict(sorted((name, int(n)) for name, n in zip(self.names, found) if n))
