"""How far the modal decouplings are from the coupled solve: :func:`compare_decoupling` solves
one scenario under the paper's ``"rayleigh"`` decoupling, the ``"diagonal"`` one and
``"coupled"``, and reports how far each is from the coupled answer.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import response
from ._capture import capture_records
from .errors import DecouplingWarning, warn_at_caller
from .model import SuspensionModel

__all__ = ["DecouplingComparison", "compare_decoupling"]


@dataclass(frozen=True)
class DecouplingComparison:
    """Responses of one scenario under each decoupling and their distance from the coupled one.

    ``responses[name]`` is the :class:`~tractor_fem.Response`; ``max_difference[name]`` is
    ``max_{t, i} |x_name - x_coupled| / max_{t, i} |x_coupled|`` (0 for "coupled");
    ``max_abs_difference[name]`` the same without the division (m).
    """

    responses: dict[str, Any]
    max_difference: dict[str, float]
    max_abs_difference: dict[str, float]
    scale: float

    def text(self) -> str:
        lines = [f"{'decoupling':<10}  {'max|x - x_coupled| (m)':>22}  {'relative':>9}"]
        for name in ("rayleigh", "diagonal", "coupled"):
            lines.append(f"{name:<10}  {self.max_abs_difference[name]:22.4e}  {self.max_difference[name]:9.3e}")
        return "\n".join(lines)


def compare_decoupling(
    model: SuspensionModel,
    t_span: Sequence[float],
    n_elements: int,
    *,
    boundary: Sequence[Any] | None = None,
    initial: Sequence[Any] | None = None,
    damped: bool = True,
    derivatives: str = "central",
) -> DecouplingComparison:
    """Solve the scenario with ``decoupling="rayleigh"``, ``"diagonal"`` and ``"coupled"``
    (:func:`tractor_fem.free_response`) and measure the first two against the third."""
    # Measuring the decoupling error is the point here: no DecouplingWarning about it. The other
    # warnings are given again, also when a later solve fails (they were shown as they arose);
    # captured in this thread alone, since a sweep's cases may run in threads.
    caught: list[tuple[str, type[Warning]]] = []
    try:
        with capture_records() as caught:
            responses = {
                name: response.free_response(
                    model,
                    t_span,
                    n_elements,
                    boundary=boundary,
                    initial=initial,
                    decoupling=name,
                    damped=damped,
                    derivatives=derivatives,
                )
                for name in ("rayleigh", "diagonal", "coupled")
            }
    finally:
        for text, category in caught:
            if not issubclass(category, DecouplingWarning):
                warn_at_caller(text, category)
    ref = responses["coupled"].x
    scale = float(np.max(np.abs(ref)))
    if not scale > 0:
        raise ValueError("boundary/initial: the coupled response is identically zero; nothing to compare against")
    absd = {name: float(np.max(np.abs(r.x - ref))) for name, r in responses.items()}
    rel = {name: v / scale for name, v in absd.items()}
    return DecouplingComparison(responses=responses, max_difference=rel, max_abs_difference=absd, scale=scale)
