"""A plant's units as data: :class:`PlantUnits` (input, output, order) and the units derived from them.

The error model is ``e^(n) + ... = -b0·u + F`` with ``e`` in the plant's output unit ``y`` and the command ``u`` in
its input unit, so every other unit follows from those two and the plant order ``n``: b0 is ``y/(s^n u)``, the
disturbance F and its estimate ``y/s^n``, the controller gain ``kx`` and the noise gain ``u/y``, the observer's
states ``y, y/s, ..., y/s^n, ...``; frequencies are in rad/s and times in s whatever the plant.

The unit tables of the documents (:mod:`eadrc.export`) are written once as templates with placeholders
(:meth:`PlantUnits.render`), never as one plant's words rewritten for another.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass

__all__ = ["PlantUnits"]

_PLACEHOLDER = re.compile(r"\{(\w+)\}")
_SUPERSCRIPT = {1: "", 2: "²", 3: "³", 4: "⁴"}
"""The order as the figures' labels raise ``s`` to it (``^n`` beyond 4)."""


def _quotient(unit: str) -> bool:
    """Whether ``unit`` needs parentheses as a factor or a base: a quotient, a power or an explicit product."""
    return any(c in unit for c in "/^*")


def _factor(unit: str) -> str:
    """``unit`` as a factor of a product or the numerator of a quotient (``rad/s`` → ``(rad/s)``; ``N m`` stays)."""
    return f"({unit})" if _quotient(unit) else unit


def _divisor(unit: str) -> str:
    """``unit`` after a ``/`` (any compound unit in parentheses: ``/(N m)``, ``/(rad/s)``)."""
    return f"({unit})" if _quotient(unit) or " " in unit else unit


def _square(unit: str) -> str:
    """``unit`` squared: ``V^2``, a product term by term (``N m`` → ``N^2 m^2``), else ``(rad/s)^2``."""
    if _quotient(unit):
        return f"({unit})^2"
    return " ".join(f"{part}^2" for part in unit.split())


@dataclass(frozen=True)
class PlantUnits:
    """The units of a plant's input and output and the plant order ``n`` of its observer, with derived units.

    Parameters
    ----------
    input : str
        The command's unit (``N m`` for a torque-driven chain).
    output : str
        The measured output's unit (``rad`` for a disc angle).
    order : int
        The plant order ``n`` of the error model (the observer's).

    Examples
    --------
    >>> u = PlantUnits("N m", "rad", 2)
    >>> u.b0, u.disturbance, u.gain
    ('rad/(s^2 N m)', 'rad/s^2', 'N m/rad')
    >>> PlantUnits("V", "rad/s", 4).b0, PlantUnits("V", "rad/s", 4).b0_inline
    ('(rad/s)/(s^4 V)', 'rad/s/(s^4 V)')
    >>> PlantUnits("V", "rad/s", 4).render("{u}/{y_div}"), PlantUnits("V", "rad/s", 4).render("{y}")
    ('V/(rad/s)', 'rad/s')
    """

    input: str = "N m"
    output: str = "rad"
    order: int = 2

    @classmethod
    def of(cls, plant: object | None, order: int | None = None) -> PlantUnits:
        """The units of ``plant`` (its ``input_unit`` and ``output_unit``) with an observer of plant order ``order``
        (None: the plant's relative degree, else 2); ``plant`` None: the plants' default units ``N m``, ``rad``."""
        if order is None:
            order = getattr(plant, "relative_degree", None) or 2
        if plant is None:
            return cls(order=order)
        return cls(plant.input_unit, plant.output_unit, order)  # type: ignore[attr-defined]

    @property
    def b0(self) -> str:
        """The input gain b0 (and the plant's high-frequency gain): ``y/(s^n u)``."""
        return f"{_factor(self.output)}/(s^{self.order} {self.input})"

    @property
    def b0_inline(self) -> str:
        """b0's unit with the plant's units written as they are (the C header and the figures' legends)."""
        return f"{self.output}/(s^{self.order} {self.input})"

    @property
    def disturbance(self) -> str:
        """The total disturbance F of the error model and its estimate F̂: ``y/s^n``."""
        return f"{_factor(self.output)}/s^{self.order}"

    @property
    def disturbance_label(self) -> str:
        """F's unit as the figures write it (superscript order, the output unit as it is): ``rad/s²``."""
        return f"{self.output}/s{_SUPERSCRIPT.get(self.order, f'^{self.order}')}"

    @property
    def gain(self) -> str:
        """Input per output (the gain ``kx`` from the error to the command, the noise gain |Gn|): ``u/y``."""
        return f"{_factor(self.input)}/{_divisor(self.output)}"

    @property
    def states(self) -> str:
        """The observer's states: the error, its derivatives, F and the disturbance's derivatives."""
        y, n = _factor(self.output), self.order
        return (f"names: e [{self.output}], e_d1 [{y}/s], ..., F [{y}/s^{n}], and the disturbance's derivatives "
                f"[{y}/s^({n}+i)]")

    def _values(self) -> dict[str, str]:
        return {"output": self.output, "input": self.input, "y": _factor(self.output), "u": _factor(self.input),
                "y_div": _divisor(self.output), "u_div": _divisor(self.input), "y2": _square(self.output),
                "u2": _square(self.input), "F": self.disturbance, "b0": self.b0, "gain": self.gain,
                "states": self.states}

    def render(self, template: str) -> str:
        """``template`` with its placeholders replaced by these units.

        ``{output}``, ``{input}``: the units as they are; ``{y}``, ``{u}``: as a factor or a numerator (a
        quotient in parentheses), or as they are when the placeholder is the whole template; ``{y_div}``,
        ``{u_div}``: after a ``/``; ``{y2}``, ``{u2}``: squared; ``{F}``, ``{b0}``, ``{gain}``, ``{states}``: the
        properties of the same names. A text without placeholders is returned as it is.
        """
        values = self._values()
        whole = {"{y}": self.output, "{u}": self.input}
        if template in whole:
            return whole[template]
        return _PLACEHOLDER.sub(lambda m: values[m.group(1)], template)

    def render_all(self, templates: Mapping[str, str]) -> dict[str, str]:
        """Every template of ``templates`` rendered (:meth:`render`), keys kept."""
        return {k: self.render(v) for k, v in templates.items()}
