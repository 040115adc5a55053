"""Hydrodynamic damping: quadratic drag in every degree of freedom, relative to the water.

Sources: paper eqs 35-36 (F = -1/2 rho C_D A U|U|); Hoerner (1965) Fluid-Dynamic Drag,
ch. 6 eq. 27, for the axial drag of a streamlined body on its frontal area pi b^2:
C_D = C_f [3 (a/b) + 4.5 (b/a)^0.5 + 21 (b/a)^2], with the laminar (Blasius) flat-plate
friction C_f = 1.328 / sqrt(Re) of the paper's sub-critical regime (Re = U 2a / nu).
Sway, heave, pitch and yaw use strip theory over the hull (Fossen 2011 eq. 6.110,
MSS `crossFlowDrag`): dF = -1/2 rho C_D h(x) U(x)|U(x)| dx with U(x) = v + x r (sway,
yaw) or w - x q (heave, pitch), integrated by Gauss-Legendre quadrature; the fins add
flat-plate cross-flow drag at their stations: dorsal and caudal in sway and yaw,
pectorals in heave and pitch. Roll drag is the fins' strip integral
K = -1/2 rho C_D p|p| sum c (r2^4 - r1^4) / 4 of plates between radii r1 and r2.
The tail's fin is taken at rest on the centre line here; its reactive force while it
beats is the propulsion FMU's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .jit import kernel
from .parameters import Fish, Water

STRIPS = 16  # Gauss-Legendre nodes along the hull; exact for polynomials of degree 31


def hoerner_form_factor(a: float, b: float) -> float:
    """Hoerner's streamlined-body bracket 3 (a/b) + 4.5 (b/a)^0.5 + 21 (b/a)^2 [-]."""
    return 3.0 * a / b + 4.5 * math.sqrt(b / a) + 21.0 * (b / a) ** 2


@kernel
def drag_force(nu_r, rho: float, axial: float, roll: float, sway_x, sway_cda, heave_x, heave_cda
               ) -> tuple[float, ...]:
    """Damping force D(nu_r) nu_r moved to the right-hand side: -D nu_r [N, N m], for the
    coefficients of `DragModel` (stations as arrays or tuples [m], C_D A [m2])."""
    u, v, w, p, q, r = nu_r
    y = n = z = m = 0.0
    for i in range(len(sway_x)):
        local = v + sway_x[i] * r
        dy = -0.5 * rho * sway_cda[i] * local * abs(local)
        y += dy
        n += sway_x[i] * dy
    for i in range(len(heave_x)):
        local = w - heave_x[i] * q
        dz = -0.5 * rho * heave_cda[i] * local * abs(local)
        z += dz
        m -= heave_x[i] * dz
    return -axial * math.sqrt(abs(u)) * u, y, z, -roll * p * abs(p), m, n


@dataclass(frozen=True)
class DragModel:
    """Precomputed drag stations of one fish in one water (see the module docstring)."""
    rho: float
    axial: float                # X = -axial sqrt|u| u [N / (m/s)^1.5]
    sway_x: np.ndarray          # stations [m]
    sway_cda: np.ndarray        # C_D times area at each station [m2]
    heave_x: np.ndarray
    heave_cda: np.ndarray
    roll: float                 # K = -roll p|p| [N m s2]

    def force(self, nu_r) -> tuple[float, ...]:
        """-D(nu_r) nu_r [N, N m] (`drag_force`)."""
        return drag_force(nu_r, self.rho, self.axial, self.roll, self.sway_x, self.sway_cda, self.heave_x,
                          self.heave_cda)


def drag_model(fish: Fish, water: Water) -> DragModel:
    """The drag stations and coefficients of `fish` in `water`."""
    a, b, rho, visc = fish.semi_length, fish.body_radius, water.water_density, water.kinematic_viscosity
    nodes, weights = np.polynomial.legendre.leggauss(STRIPS)
    x_hull = a * nodes
    cda_hull = fish.crossflow_drag_coefficient * a * weights * 2.0 * b * np.sqrt(1.0 - nodes ** 2)
    x_caudal = -a - sum(fish.link_lengths) - 0.5 * fish.fin_chord
    x_pectoral = a - fish.nose_length
    cd_fin = fish.fin_drag_coefficient
    caudal_area = fish.fin_span * fish.fin_chord
    sway_x = np.append(x_hull, [0.0, x_caudal])
    sway_cda = np.append(cda_hull, [cd_fin * fish.dorsal_fin_area, cd_fin * caudal_area])
    heave_x = np.append(x_hull, [x_pectoral])
    heave_cda = np.append(cda_hull, [cd_fin * fish.pectoral_fin_area])

    # Axial: Hoerner body drag on pi b^2 plus the fins' two-sided laminar friction.
    # Both scale as sqrt(nu / L) |u|^1.5, so they fold into one coefficient.
    hull = math.pi * b * b * hoerner_form_factor(a, b) * math.sqrt(visc / (2.0 * a))
    fins = 2.0 * (fish.dorsal_fin_area + fish.pectoral_fin_area + caudal_area) * math.sqrt(visc / fish.fin_chord)
    axial = 0.5 * rho * 1.328 * (hull + fins)

    def plate(area: float, r1: float, r2: float) -> float:
        """Integral of chord x r^3 over a rectangular plate of `area` from r1 to r2 [m5]."""
        return 0.0 if area == 0.0 else area / (r2 - r1) * (r2 ** 4 - r1 ** 4) / 4.0

    roll_integral = (plate(fish.dorsal_fin_area, b, b + math.sqrt(fish.dorsal_fin_area))
                     + 2.0 * plate(0.5 * fish.pectoral_fin_area, b, b + math.sqrt(0.5 * fish.pectoral_fin_area))
                     + 2.0 * plate(0.5 * caudal_area, 0.0, 0.5 * fish.fin_span))
    return DragModel(rho=rho, axial=axial, sway_x=sway_x, sway_cda=sway_cda, heave_x=heave_x,
                     heave_cda=heave_cda, roll=0.5 * rho * cd_fin * roll_integral)
