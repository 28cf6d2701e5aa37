"""The seed paper's nondimensional units and converters to and from SI.

Chen, Li & Marshall (2019), Sec. II.A.1: L0 = 100 r_p, U0 = 10 m/s, M0 = ρ_f L0³, T0 = L0/U0.
The paper prints "L0 = 100 r_p = 0.01 m"; with r_p = 10 µm, 100 r_p is **1 mm**, and only
L0 = 1 mm reproduces ν* = μ/(ρ_f L0 U0) = 0.001 of Table I and M0 = 1e-9 kg. We use 1 mm.

A quantity's dimension is given by name (``"length"``, ``"kernel"``, …) or as exponents
``(L, M, T)``; ``to_si(x, q)`` multiplies by L0^a M0^b T0^c and ``from_si`` divides.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from smolagg._checks import positive

#: Dimension exponents (length, mass, time) of the quantities the toolkit converts.
DIMENSIONS: dict[str, tuple[int, int, int]] = {
    "length": (1, 0, 0),
    "mass": (0, 1, 0),
    "time": (0, 0, 1),
    "velocity": (1, 0, -1),
    "acceleration": (1, 0, -2),
    "density": (-3, 1, 0),
    "number_density": (-3, 0, 0),
    "dynamic_viscosity": (-1, 1, -1),
    "kinematic_viscosity": (2, 0, -1),
    "dissipation_rate": (2, 0, -3),
    "surface_energy": (0, 1, -2),
    "pressure": (-1, 1, -2),
    "modulus": (-1, 1, -2),
    "force": (1, 1, -2),
    "energy": (2, 1, -2),
    "torque": (2, 1, -2),
    "kernel": (3, 0, -1),
    "rate": (0, 0, -1),
    "damping": (0, 1, -1),
    "dimensionless": (0, 0, 0),
}


@dataclass(frozen=True)
class PaperUnits:
    """Reference scales of the seed paper's nondimensionalisation.

    Parameters
    ----------
    particle_radius : float
        r_p [m]; L0 = 100 r_p. Default 10 µm (the paper).
    velocity_scale : float
        U0 [m/s]. Default 10 m/s.
    fluid_density : float
        ρ_f [kg/m³]; M0 = ρ_f L0³. Default 1 kg/m³.
    """

    particle_radius: float = field(default=10.0e-6, metadata={"unit": "m"})
    velocity_scale: float = field(default=10.0, metadata={"unit": "m/s"})
    fluid_density: float = field(default=1.0, metadata={"unit": "kg/m^3"})

    def __post_init__(self) -> None:
        positive("particle_radius", self.particle_radius, "m")
        positive("velocity_scale", self.velocity_scale, "m/s")
        positive("fluid_density", self.fluid_density, "kg/m^3")

    @property
    def length(self) -> float:
        """L0 = 100 r_p [m]."""
        return 100.0 * self.particle_radius

    @property
    def velocity(self) -> float:
        """U0 [m/s]."""
        return self.velocity_scale

    @property
    def mass(self) -> float:
        """M0 = ρ_f L0³ [kg]."""
        return self.fluid_density * self.length**3

    @property
    def time(self) -> float:
        """T0 = L0/U0 [s]."""
        return self.length / self.velocity_scale

    def scale(self, quantity: str | tuple[int, int, int]) -> float:
        """SI value of one nondimensional unit of ``quantity`` (a name in ``DIMENSIONS`` or
        exponents (L, M, T))."""
        if isinstance(quantity, str):
            if quantity not in DIMENSIONS:
                raise ValueError(
                    f"quantity must be one of {', '.join(sorted(DIMENSIONS))}; got {quantity!r}"
                )
            a, b, c = DIMENSIONS[quantity]
        else:
            a, b, c = quantity
        return self.length**a * self.mass**b * self.time**c

    def to_si(self, value, quantity: str | tuple[int, int, int]):
        """Nondimensional ``value`` → SI."""
        return value * self.scale(quantity)

    def from_si(self, value, quantity: str | tuple[int, int, int]):
        """SI ``value`` → nondimensional."""
        return value / self.scale(quantity)


#: The seed paper's units (r_p = 10 µm, U0 = 10 m/s, ρ_f = 1 kg/m³).
PAPER_UNITS = PaperUnits()


#: Time units accepted by :func:`parse_time`, in seconds ("T0" is the paper's T0 = 0.1 ms).
TIME_UNITS: dict[str, float] = {
    "s": 1.0,
    "ms": 1e-3,
    "us": 1e-6,
    "µs": 1e-6,
    "min": 60.0,
    "h": 3600.0,
    "T0": PAPER_UNITS.time,
}


def parse_time(value: object, name: str = "time") -> float:
    """A time in seconds from a number [s] or a string with a unit: ``"10s"``, ``"10 s"``,
    ``"5ms"``, ``"20 T0"`` (the paper's T0 = 0.1 ms), ``"2 min"``. Must be finite and > 0."""
    if isinstance(value, (bool, type(None))):
        raise ValueError(f"{name} must be a time, got {value!r}")
    if isinstance(value, (int, float)):
        return positive(name, value, "s")
    text = str(value).strip()
    for unit in sorted(TIME_UNITS, key=len, reverse=True):
        if text.endswith(unit):
            number = text[: -len(unit)].strip()
            try:
                x = float(number)
            except ValueError:
                break
            return positive(name, x * TIME_UNITS[unit], "s")
    try:
        return positive(name, float(text), "s")
    except ValueError:
        pass
    units = ", ".join(TIME_UNITS)
    raise ValueError(
        f"{name} must be a time in seconds or a number with a unit ({units}), got {value!r}"
    )
