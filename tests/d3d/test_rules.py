"""app.d3d.rules on typed values: what both front ends enforce, in the model's field names.

The loader's and the device's own tests check the words each prints; these check the rules alone, with
values worked out by hand from the SetLight rules (docs/d3d9-lighting.md, validation)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from app.d3d import Light, Material, rules
from app.d3d.rules import Problem

SPOT = Light(type="spot", diffuse=(1.0, 1.0, 1.0, 1.0), direction=(0.0, 0.0, 1.0), range=10.0, attenuation0=1.0,
             theta=0.5, phi=1.0)


def test_a_valid_light_has_no_problem():
    assert rules.light_problem(SPOT) is None


@pytest.mark.parametrize("changes, problem", [
    # phi below theta: the cone's outer angle inside its inner one
    (dict(theta=0.8, phi=0.5), Problem("phi", "must be >= theta (0.8 radians) for a spot light, got 0.5 radians")),
    # the first field in D3DLIGHT9's order is named, and a vector names its entry
    (dict(specular=(0.0, math.inf, 0.0, 0.0), range=-1.0), Problem("specular", "must be a finite 32-bit float, got inf", (1,))),
    (dict(range=-1.0), Problem("range", "must be >= 0, got -1")),
    # float32(pi) is a valid Phi, a little above pi; pi + 1e-6 is above float32(pi)
    (dict(phi=math.pi + 1e-6), Problem("phi", f"must be <= {float(np.float32(math.pi)):g} radians, got "
                                              f"{math.pi + 1e-6:g} radians")),
    (dict(direction=(0.0, 0.0, 0.0)), Problem("direction", "a spot light needs a non-zero direction")),
    (dict(type="lamp"), Problem("type", "must be one of 'point', 'spot', 'directional', got 'lamp'")),
], ids=["phi-below-theta", "first-field-first", "negative-range", "phi-above-float32-pi", "zero-direction",
        "unknown-type"])
def test_light_problems_name_the_models_field(changes, problem):
    from dataclasses import replace
    assert rules.light_problem(replace(SPOT, **changes)) == problem


def test_float32_pi_is_a_valid_phi_and_the_held_light_keeps_it():
    held = rules.held(Light(**{**SPOT.__dict__, "phi": math.pi}))
    assert rules.light_problem(Light(**{**SPOT.__dict__, "phi": math.pi})) is None
    assert held.phi == float(np.float32(math.pi)) > math.pi


def test_problem_names_a_field_the_front_ends_way():
    p = Problem("diffuse", "must be a finite 32-bit float, got nan", (2,))
    assert p.at("diffuse") == "diffuse[2]" and p.at("light.Diffuse") == "light.Diffuse[2]"
    assert Problem("positions", "m", (5, 3)).at('vertex_data["position"]') == 'vertex_data["position"][5][3]'


def test_material_power_may_be_any_finite_number():
    assert rules.material_problem(Material(power=-3.0)) is None
    assert rules.material_problem(Material(power=math.nan)) == Problem("power", "must be a finite number, got nan")


def test_rows_are_named_from_start():
    a = np.zeros((4, 3))
    a[2, 1] = np.inf
    assert rules.rows_problem(a, "position", start=10) == Problem("position", "must be a finite 32-bit float, got inf",
                                                                  (12, 1))
