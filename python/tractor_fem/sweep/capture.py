"""Per-thread capture of the warnings a sweep's cases raise: the names of the package's leaf
module ``tractor_fem._capture`` (one router for the whole process, whichever name is imported)."""

from __future__ import annotations

from .._capture import capture_records, capture_warnings, routing

__all__ = ["capture_records", "capture_warnings", "routing"]
