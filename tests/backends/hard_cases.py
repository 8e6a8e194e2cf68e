"""What D3D9 computes for each scene of assets/scenes/hard/, worked out by hand.

Every hard scene opens with a comment saying what it stresses and what D3D9 does there; the numbers
below follow from that comment and the spec's formulas applied to the scene's own light, material and
vertices (all these scenes have View = World = identity: view space is the positions as written).
Where D3D9's arithmetic reaches an edge (a light on a vertex, H = 0, a vertex on a cone edge or at
Range), the value is written down as the comment states it, not derived through a guard.

Each entry: per draw, a function of the draw's positions (n, 3) giving colour0 (n, 4) and colour1
rgb (n, 3); and the draws whose vertices all share one colour, whose inside pixels must show it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lighting_cases import halfway_factor

GA_10, GA_18, GA_20 = 0x10 / 255, 0x18 / 255, 0x20 / 255    # D3DRS_AMBIENT 0x00101010, ...181818, ...202020


@dataclass(frozen=True)
class Hard:
    draws: tuple             # per draw: positions (n, 3) -> (colour0 (n, 4), colour1 rgb (n, 3))
    uniform: tuple = ()      # draws whose every vertex has one colour (pixels checked inside them)
    atol: float = 5e-5       # float32 against these float64 numbers: a fraction of one 8-bit step


def const(c0, c1=(0.0, 0.0, 0.0)):
    """Every vertex of the draw gets colour0 = c0 (rgba) and colour1 = c1 (rgb)."""
    return lambda p: (np.tile(np.asarray(c0, np.float64), (len(p), 1)), np.tile(np.asarray(c1, np.float64), (len(p), 1)))


def per_vertex(fn):
    """A draw whose colours follow fn(position) -> (colour0 rgba, colour1 rgb), vertex by vertex."""
    def colours(p):
        c = [fn(np.asarray(v, np.float64)) for v in p]
        return np.array([np.clip(a, 0, 1) for a, _ in c]), np.array([np.clip(b, 0, 1) for _, b in c])
    return colours


def grey(v, a=1.0):
    return (v, v, v, a)


# --- normals ---------------------------------------------------------------------------------------
# normals_zero: N = 0, with or without NORMALIZENORMALS and per pixel: no diffuse, no specular;
# colour0 = Ce + Ca·(Ga + La) = (0.1, 0, 0.2) + 0.5·(32/255 + (0.2, 0.4, 0.1)), colour1 = 0.
_ZERO = (*(np.array([0.1, 0.0, 0.2]) + 0.5 * (GA_20 + np.array([0.2, 0.4, 0.1]))), 1.0)
NORMALS_ZERO = Hard((const(_ZERO),) * 3, uniform=(0, 1, 2))

# normals_unnormalized: L = H = (0, 0, -1), N along -z of length s; Ld = 0.25, Ls = 0.1, Power 2:
# off: colour0 = 0.25·s, colour1 = 0.1·s²;  on: N·L = N·H = 1 (s = 0.5), or 0.8 for the tilted
# (0, -1.8, -2.4) = 3·(0, -0.6, -0.8).
NORMALS_UNNORMALIZED = Hard((const(grey(0.25 * 0.5), grey(0.1 * 0.25)[:3]),     # length 0.5, off
                             const(grey(0.75), grey(0.9)[:3]),                    # length 3, off: 0.1·9
                             const(grey(0.25), grey(0.1)[:3]),                    # length 0.5, on
                             const(grey(0.25 * 0.8), grey(0.1 * 0.64)[:3])),       # length 3 tilted, on
                            uniform=(0, 1, 2, 3))

# --- light geometry ---------------------------------------------------------------------------------
# grazing: L = (-1, 0, 0), LOCALVIEWER FALSE: H = (-1, 0, -1)/√2. N·L = +1e-6, -1e-6, 0: diffuse
# Ld·1e-6 at most; specular only where N·L > 0, (N·H)^8 = ((1 + 1e-6)/√2)^8 ≈ 1/16. Emissive blue.
_S16 = ((1 + 1e-6) / math.sqrt(2)) ** 8
GRAZING = Hard((const((1e-6, 1e-6, 0.2 + 1e-6, 1.0), (_S16,) * 3), const((0, 0, 0.2, 1)), const((0, 0, 0.2, 1))),
               uniform=(0, 1, 2))


def _light_at_vertex(P):
    # point light at (0, 0, 10), Atten = 1/(0.125·d); N = (-0.6, 0, -0.8); Ce = (0, 0.1, 0), Ga = 0x18
    d = math.hypot(P[0], P[1])
    if d == 0:                        # the vertex on the light: (1, Ce.g + Ca.g·Ga.g, 1), no specular
        return (1.0, 0.1 + GA_18, 1.0, 1.0), (0.0, 0.0, 0.0)
    atten = 1.0 / (0.125 * d)
    N = np.array([-0.6, 0.0, -0.8])
    L = np.array([-P[0], -P[1], 0.0]) / d
    n_dot_l = 0.6 * P[0] / d
    rgb = (np.array([0.0, 0.1, 0.0]) + GA_18 + np.array([0.1, 0.0, 0.05]) * atten
           + np.array([1.0, 0.8, 0.4]) * max(n_dot_l, 0.0) * atten)
    spec = 0.5 * halfway_factor(N, L, P, 10.0, True) * atten
    return (*rgb, 1.0), (spec,) * 3


LIGHT_AT_VERTEX = Hard((per_vertex(_light_at_vertex),) * 2)


def _halfway_local(P):
    # L = (0, 0, 1), N = (0, 0.6, 0.8), E = -P/|P|: on the view axis H = L + E = 0, so no specular
    if P[0] == 0 and P[1] == 0:
        return (*([GA_10 + 0.24] * 3), 1.0), (0.0, 0.0, 0.0)
    return (*([GA_10 + 0.24] * 3), 1.0), (halfway_factor([0.0, 0.6, 0.8], [0.0, 0.0, 1.0], P, 1.0, True),) * 3


# halfway_zero: colour0 = Ga + Cd·Ld·0.8 = 16/255 + 0.5·0.6·0.8; LOCALVIEWER FALSE gives H = 0 everywhere
HALFWAY_ZERO = Hard((const(grey(GA_10 + 0.24)), per_vertex(_halfway_local)), uniform=(0,))

# --- specular power ---------------------------------------------------------------------------------
# L = H = (0, 0, -1); the five quads have N·L = N·H = c = 1, 0.9999, 0.99, 0.5, 0; Ld = 0.2, Ls = 0.6:
# colour0 = 0.2·c, colour1 = 0.6·c^Power where c > 0 (Power 0: 0.6), 0 where c = 0.
_C = (1.0, 0.9999, 0.99, 0.5, 0.0)


def _power(power, atol=5e-5):
    draws = tuple(const(grey(0.2 * c), (0.0 if c == 0 else 0.6 * (1.0 if power == 0 else c ** power),) * 3)
                  for c in _C)
    return Hard(draws, uniform=(0, 1, 2, 3, 4), atol=atol)


POWER_ZERO, POWER_TINY = _power(0.0), _power(1e-3)
POWER_HUGE = _power(1e4, atol=2e-3)      # (N·H)^10000: float32's relative error times 10^4

# --- spots ------------------------------------------------------------------------------------------


def _theta_eq_phi(P):
    # spot at the eye along +z, Theta = Phi = 0.8: full light (La + Ld·N·L, N·L = 10/d) within radius
    # 10·tan(0.4) of the axis, nothing outside
    d = float(np.linalg.norm(P))
    if math.hypot(P[0], P[1]) < 10 * math.tan(0.4):
        return (*(GA_10 + np.array([0.0, 0.1, 0.2]) + np.array([1.0, 0.9, 0.6]) * 10 / d), 1.0), (0.0,) * 3
    return grey(GA_10), (0.0,) * 3


def _theta_zero(P):
    # Theta = 0: everything inside Phi = 1.2 takes the falloff ((rho - cos 0.6)/(1 - cos 0.6))^2, rho = 10/d
    rho = 10 / float(np.linalg.norm(P))
    spot = ((rho - math.cos(0.6)) / (1 - math.cos(0.6))) ** 2 if math.hypot(P[0], P[1]) < 10 * math.tan(0.6) else 0.0
    return grey(GA_10 + 0.8 * rho * spot), (0.0,) * 3


def _phi_pi(P):
    # two spots at (0, 0, 8) along ±x with Phi = pi; d = |(x, y, 2)|, N·L = 2/d, rho = ±x/d.
    # Phi is a float32 in D3D9: float32(pi) = 3.14159274 > pi, so cos(Phi/2) = -4.371139e-8 < 0.
    # red (Theta = Phi = float32(pi), a hard edge at cos = -4.4e-8): rho = x/d > -4.4e-8, Spot = 1, for
    # x >= 0: the column x = 0 (rho = 0 exactly) is INSIDE the cone. blue (Theta = 1): x < 0 with falloff
    # 1, Spot = (rho - cos(Phi/2)) / (cos(0.5) - cos(Phi/2)); at x = 0 that is 4.4e-8/0.88 = 5e-8: nothing.
    x, y = P[0], P[1]
    d = math.sqrt(x * x + y * y + 4.0)
    c_phi = math.cos(float(np.float32(math.pi)) / 2)
    assert -4.5e-8 < c_phi < -4.3e-8
    red = 2 / d if x >= 0 else 0.0
    blue = 2 / d * min(1.0, (-x / d - c_phi) / (math.cos(0.5) - c_phi)) if x <= 0 else 0.0
    return (GA_10 + red, GA_10, GA_10 + blue, 1.0), (0.0,) * 3


def _cone_edge(P):
    # Theta = 0.5, cos(Phi/2) = 0.8; rho = N·L = 10/d. Axis: Spot 1; the ring at radius 7.5 sits on the
    # outer edge (rho = 0.8 exactly): 0; the ring at 2.5534516 on the inner edge: 1 from either side.
    r = math.hypot(P[0], P[1])
    spot = 0.0 if r > 7 else 1.0
    return (*(GA_10 + np.array([0.9, 0.9, 1.0]) * 10 / float(np.linalg.norm(P)) * spot), 1.0), (0.0,) * 3


SPOT_THETA_EQ_PHI = Hard((per_vertex(_theta_eq_phi),))
SPOT_THETA_ZERO = Hard((per_vertex(_theta_zero),))
SPOT_PHI_PI = Hard((per_vertex(_phi_pi),))
SPOT_CONE_EDGE = Hard((per_vertex(_cone_edge),))

# --- range and attenuation -------------------------------------------------------------------------


def _range_edge(P):
    # point light at (0, 0, 7), Range 5, Atten = 1/(0.5 + 0.1·d); grid at z = 11, N = (0, 0, -1).
    # Lit: the five vertices within radius 3 (d <= 5: (0, 0) at 4, (±3, 0), (0, ±3) at exactly 5).
    x, y = P[0], P[1]
    if x * x + y * y > 9:
        return grey(GA_10), (0.0,) * 3
    d = math.sqrt(x * x + y * y + 16)
    atten = 1 / (0.5 + 0.1 * d)
    L = np.array([-x, -y, -4.0]) / d
    rgb = GA_10 + 0.1 * atten + np.array([0.9, 0.7, 0.3]) * (4 / d) * atten
    return (*rgb, 1.0), (0.25 * halfway_factor([0, 0, -1.0], L, P, 4.0, True) * atten,) * 3


RANGE_EDGE = Hard((per_vertex(_range_edge),))

# attenuation_huge: Atten ~1e-32, 1/inf = 0 and a flushed denormal: colour0 = Ce + Ca·Ga only
ATTENUATION_HUGE = Hard((const((0.1 + 0x30 / 255, 0x40 / 255, 0x50 / 255, 1.0)),), uniform=(0,))
# attenuation_tiny: ambient sums overflow to +inf; Ca = (1, 0, 0), Cd = (0, 1, 0), Ce = (0, 0, 0.3):
# a channel whose factor is 0 keeps its own value (0·inf = 0). Left N·L < 0, right N·L > 0.
ATTENUATION_TINY = Hard((const((1.0, 0.0, 0.3, 1.0)), const((1.0, 1.0, 0.3, 1.0))), uniform=(0, 1))

# --- rasterization and saturation ---------------------------------------------------------------------
# degenerate_triangles: N·L = 1: colour0 = Ga + Ld = 32/255 + (0.8, 0.6, 0.4), in FLAT and GOURAUD
_DEGENERATE = (GA_20 + 0.8, GA_20 + 0.6, GA_20 + 0.4, 1.0)
DEGENERATE_TRIANGLES = Hard((const(_DEGENERATE),) * 2, uniform=(0, 1))

# saturation: N·L = N·H = 1, Ld = (4, 0.5, -1), Ls = 2, Ga = 64/255, Ce = (0.6, 0, 0.3):
#   material (Cd = (0.5, 0.8, 1.0, 1.5), Cs = (0, 0.1, 0.2)): colour0 = sat(Ce + Ga + Cd·Ld), alpha sat(1.5);
#   vertex colours (Cd = 0x80FF8040, Cs = 0x00402010): the same with those.
_GA40 = 0x40 / 255
_CD_V = np.array([0xFF, 0x80, 0x40]) / 255
_CS_V = np.array([0x40, 0x20, 0x10]) / 255
SATURATION = Hard((const(np.clip([0.6 + _GA40 + 0.5 * 4, _GA40 + 0.8 * 0.5, 0.3 + _GA40 - 1.0, 1.5], 0, 1),
                         np.array([0.0, 0.1, 0.2]) * 2),
                   const(np.clip([*(np.array([0.6, 0.0, 0.3]) + _GA40 + _CD_V * [4.0, 0.5, -1.0]), 0x80 / 255], 0, 1),
                         np.clip(_CS_V * 2, 0, 1))),
                  uniform=(0, 1))

# overflow_products: |N| = 10 and Atten = 5e37 overflow max(N·L, 0)·Atten and the specular factor·Atten
# past FLT_MAX; the light's green channel is 0 and 0·inf = 0: green keeps Ce + Ca·Ga = 32/255, red and
# blue saturate; colour1.rgb = (1, 0, 1) (Ls = (0.5, 0, 0.25) times a huge factor), alpha Cs.a.
OVERFLOW_PRODUCTS = Hard((const((1.0, GA_20, 1.0, 1.0), (1.0, 0.0, 1.0)),), uniform=(0,))

HARD = {"normals_zero": NORMALS_ZERO, "normals_unnormalized": NORMALS_UNNORMALIZED, "grazing": GRAZING,
        "light_at_vertex": LIGHT_AT_VERTEX, "halfway_zero": HALFWAY_ZERO, "power_zero": POWER_ZERO,
        "power_tiny": POWER_TINY, "power_huge": POWER_HUGE, "spot_theta_eq_phi": SPOT_THETA_EQ_PHI,
        "spot_theta_zero": SPOT_THETA_ZERO, "spot_phi_pi": SPOT_PHI_PI, "spot_cone_edge": SPOT_CONE_EDGE,
        "range_edge": RANGE_EDGE, "attenuation_huge": ATTENUATION_HUGE, "attenuation_tiny": ATTENUATION_TINY,
        "degenerate_triangles": DEGENERATE_TRIANGLES, "saturation": SATURATION,
        "overflow_products": OVERFLOW_PRODUCTS}
# terrain_far is about float32 precision far from the origin, not a lighting edge: its vertex colours
# are checked against the independent reference, its frame against the same terrain at the origin.
