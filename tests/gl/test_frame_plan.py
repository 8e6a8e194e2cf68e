"""No per-frame overhead for an unchanged frame: the frame is planned once (programs, vertex arrays, block
bytes, raster states), vertex arrays are made once per program and buffers, uniform blocks are written
only when their bytes change, and per-draw upload still copies the user's vertices on every draw."""
from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from app.d3d import translation
from app.gl.renderer import Renderer
from app.resources import ROOT
from app.scene import frame_draws, load_scene, parse_scene

TERRAIN = ROOT / "assets" / "scenes" / "lab" / "terrain_gouraud.toml"


@pytest.fixture
def fresh(gl_context):
    r = Renderer(gl_context)
    yield r
    r.release()


def small_terrain():
    return load_scene(TERRAIN).with_size(64, 48)


def test_an_unchanged_frame_is_planned_once_and_makes_no_vertex_arrays(fresh, monkeypatch):
    """Catches a renderer that rebuilds keys, blocks or VAOs every frame (what the old one did: a VAO made
    and released for every draw of every frame)."""
    r = fresh
    scene = small_terrain()
    draws = frame_draws(scene)
    first = r.render(scene, upload="static", draws=draws)
    plans, vaos = [], []
    real_plan, real_vao = r.plan_frame, r.ctx.vertex_array
    monkeypatch.setattr(r, "plan_frame", lambda *a, **k: plans.append(1) or real_plan(*a, **k))
    monkeypatch.setattr(r.ctx, "vertex_array", lambda *a, **k: vaos.append(1) or real_vao(*a, **k))
    for _ in range(5):
        img = r.render(scene, upload="static", draws=draws)
    assert plans == [] and vaos == []
    assert np.array_equal(img, first)
    # another scene with the same variants (a new object, other light colours) is planned again, once,
    # and reuses the vertex arrays of the same programs and buffers
    other = replace(scene, lights=tuple(replace(s, light=replace(s.light, diffuse=(0.5, 0.5, 0.5, 1.0)))
                                        for s in scene.lights))
    r.render(other, upload="static", draws=draws)
    r.render(other, upload="static", draws=draws)
    assert len(plans) == 1 and vaos == []


class CountingBuffer:
    """Stands in for a uniform buffer and counts the writes that reach it."""

    def __init__(self, buf):
        self.buf, self.writes = buf, 0

    def write(self, data):
        self.writes += 1
        self.buf.write(data)

    def bind_to_uniform_block(self, binding):
        self.buf.bind_to_uniform_block(binding)

    def release(self):
        self.buf.release()


def test_uniform_blocks_are_written_only_when_their_bytes_change(fresh):
    """Catches blocks rewritten every frame, and (the other way) a block left holding a previous scene's
    values: the frame after a light changes must show the change and equal a fresh renderer's."""
    r = fresh
    scene = small_terrain()
    draws = frame_draws(scene)
    r.render(scene, upload="static", draws=draws)
    for entry in r._blocks.values():
        entry[0] = CountingBuffer(entry[0])
    for _ in range(3):
        r.render(scene, upload="static", draws=draws)
    assert sum(e[0].writes for e in r._blocks.values()) == 0
    brighter = replace(scene, lights=tuple(replace(s, light=replace(s.light, diffuse=(1.0, 1.0, 1.0, 1.0)))
                                           for s in scene.lights))
    img = r.render(brighter, upload="static", draws=draws)
    writes = {k: e[0].writes for k, e in r._blocks.items()}
    assert sum(w for k, w in writes.items() if k[0] == "lights") >= 1
    assert sum(w for k, w in writes.items() if k[0] == "draw") == 0      # transforms and material: unchanged
    other = Renderer(r.ctx)
    assert np.array_equal(img, other.render(brighter, upload="static", draws=frame_draws(brighter)))
    other.release()
    assert not np.array_equal(img, r.render(scene, upload="static", draws=draws))


def test_scenes_alternating_over_the_same_draws_each_get_their_own_values(fresh):
    """The bench alternates configurations frame by frame; each frame must be its own scene's, whatever the
    last frame left in the shared blocks and state."""
    r = fresh
    scene = small_terrain()
    draws = frame_draws(scene)
    flat = replace(scene, lights=scene.lights[:1])
    want = {id(s): Renderer(r.ctx) for s in (scene, flat)}
    refs = {k: w.render(s, upload="static", draws=draws) for (k, w), s in zip(want.items(), (scene, flat))}
    for w in want.values():
        w.release()
    for _ in range(3):
        for s in (scene, flat):
            assert np.array_equal(r.render(s, upload="static", draws=draws), refs[id(s)])
            assert np.array_equal(r.render(s, upload="static", draws=draws, uber=True), refs[id(s)])


def test_per_draw_upload_copies_the_user_memory_on_every_draw(fresh):
    """DrawPrimitiveUP reads the vertices from user memory at each call: changing them between two frames
    of the same scene and draws changes the second frame (the plan caches the draw, not its bytes), while
    static buffers keep what they were given."""
    r = fresh
    data = {"target": {"width": 16, "height": 16, "clear": 0x00000000},
            "render_state": {"lighting": False, "cullmode": "none"},
            "draw": [{"fvf": "xyz|diffuse", "primitive": "trianglelist",
                      "positions": [[-1.0, -1.0, 0.5], [-1.0, 1.0, 0.5], [1.0, -1.0, 0.5]],
                      "diffuse": [0xFFFF0000] * 3}]}
    scene = parse_scene(data, "up.toml")
    draws = frame_draws(scene)
    red = r.render(scene, upload="up", draws=draws)
    draws[0].vertices["diffuse"][:] = 0xFF00FF00
    green = r.render(scene, upload="up", draws=draws)
    covered = red[..., 3] == 255
    assert covered.any()
    assert (red[covered][:, :3] == (255, 0, 0)).all() and (green[covered][:, :3] == (0, 255, 0)).all()
    static = r.render(scene, upload="static", draws=draws)
    draws[0].vertices["diffuse"][:] = 0xFF0000FF
    assert np.array_equal(r.render(scene, upload="static", draws=draws), static)


def test_flat_shading_takes_the_first_vertex_after_a_smooth_draw(fresh):
    """The provoking vertex is GL's last for smooth draws (faster on llvmpipe, and the same pixels there)
    and D3D9's first for flat ones, set per draw: a flat triangle drawn after a gouraud one in the same frame
    has its first vertex's colour. Catches the state left at the last vertex."""
    r = fresh
    tri = [[-1.0, -1.0, 0.5], [-1.0, 1.0, 0.5], [1.0, -1.0, 0.5]]
    data = {"target": {"width": 16, "height": 16, "clear": 0x00000000},
            "render_state": {"lighting": False, "cullmode": "none"},
            "draw": [{"fvf": "xyz|diffuse", "positions": [[x, y, 0.9] for x, y, _ in tri],
                      "diffuse": [0xFF102030] * 3},
                     {"fvf": "xyz|diffuse", "positions": tri, "diffuse": [0xFFFF0000, 0xFF00FF00, 0xFF0000FF],
                      "render_state": {"shademode": "flat"}}]}
    img = r.render(parse_scene(data, "flat.toml"))
    covered = img[..., 3] == 255
    assert (img[covered][:, :3] == (255, 0, 0)).all()


def test_a_float_target_gets_the_saturated_colour(fresh):
    """The output merge leaves the saturation to a fixed-point colour buffer, which saturates on write; a
    caller's float colour buffer gets a variant that saturates itself. hard/saturation pushes every
    channel past 1: the float frame must hold 1 there, not the sum. Catches the clamp left out for any
    target."""
    r = fresh
    scene = load_scene(ROOT / "assets" / "scenes" / "hard" / "saturation.toml")
    size = (scene.target.width, scene.target.height)
    tex = r.ctx.texture(size, 4, dtype="f4")
    depth = r.ctx.depth_renderbuffer(size)
    fbo = r.ctx.framebuffer(color_attachments=[tex], depth_attachment=depth)
    try:
        r.draw_frame(scene, fbo=fbo)
        img = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype="f4").reshape(size[1], size[0], 4)
        unorm = r.render(scene)
        assert img.max() <= 1.0 and (img[..., :3] == 1.0).any()
        # the same colours as the 8-bit frame (top row first in both), to the rounding of the 8-bit store
        assert np.abs(np.rint(img * 255.0) - unorm).max() <= 1
    finally:
        for o in (fbo, tex, depth):
            o.release()


# --- consecutive draws merged into one GL draw (Renderer.merge_steps) ---------------------------------

def lit_terrain(cells=32, shade="gouraud", size=(96, 64)):
    """The bench's terrain under its eight points, which reach every block: one variant, one set of blocks."""
    from app.bench.configs import base_scene, lights_scene, lab_scene, POINTS8
    scene = lights_scene(base_scene(*size), "points8", shade)
    return scene if cells == 32 else replace(lab_scene(scene, cells, shade), lights=POINTS8)


def render_both_ways(r, scene, draws=None):
    """(merged, one draw at a time, the merged plan's steps), both through static buffers."""
    draws = tuple(frame_draws(scene)) if draws is None else draws
    try:
        r.merge_draws = True
        merged = r.render(scene, upload="static", draws=draws)
        steps = r.plan(scene, upload="static", draws=draws).steps
        r.merge_draws = False
        r._plan = None
        single = r.render(scene, upload="static", draws=draws)
    finally:
        r.merge_draws = True
        r._plan = None
    return merged, single, steps


@pytest.mark.parametrize("path", [*sorted((ROOT / "assets" / "scenes").rglob("*.toml")), "terrain points8 gouraud",
                                  "terrain points8 flat", "terrain points8 perpixel"], ids=str)
def test_merged_draws_write_the_pixels_of_the_draws_one_by_one(fresh, path):
    """Catches a merge that is not exact: indices rebased onto the wrong first vertex, draws reordered,
    or draws merged whose programs, states or block bytes differ (every shipped scene, and the bench's
    terrain under the eight points, where all four blocks merge)."""
    if isinstance(path, str):
        scene = lit_terrain(shade=path.split()[-1])
    else:
        scene = load_scene(path)
        scene = scene.with_size(min(scene.target.width, 160), min(scene.target.height, 120))
    merged, single, _ = render_both_ways(fresh, scene)
    assert np.array_equal(merged, single)


def test_the_terrain_under_lights_that_reach_every_block_is_one_draw(fresh):
    """Catches the merge silently never happening (four draws where one would do): the four 33x33-vertex
    blocks share program, state and blocks, so they are one draw of all their indices."""
    scene = lit_terrain()
    draws = tuple(frame_draws(scene))
    merged, single, steps = render_both_ways(fresh, scene, draws)
    assert len(steps) == 1 and steps[0].draws == draws
    assert steps[0].count == 4 * 32 * 32 * 6
    assert np.array_equal(merged, single)


def test_draws_past_16_bit_indices_are_not_merged(fresh):
    """Catches a merge that overflows 16-bit indices: four 128x128-cell blocks hold 4 x 129² = 66564
    vertices, more than 0xFFFF, so only the first three merge (49923 vertices) and the fourth is drawn on
    its own; wrapped indices would draw triangles across the terrain."""
    scene = lit_terrain(cells=128)
    merged, single, steps = render_both_ways(fresh, scene)
    assert [len(s.draws) or 1 for s in steps] == [3, 1]
    assert np.array_equal(merged, single)


def test_draws_with_other_block_bytes_are_not_merged(fresh):
    """Catches a merge that compares programs and states but not the uniform blocks: the second block
    moved by another World must stay a draw of its own (only the last two, alike, merge)."""
    scene = lit_terrain()
    draws = list(frame_draws(scene))
    draws[1] = replace(draws[1], world=draws[1].world @ translation(0.0, 40.0, 0.0))
    merged, single, steps = render_both_ways(fresh, scene, tuple(draws))
    assert [len(s.draws) or 1 for s in steps] == [1, 1, 2]
    assert np.array_equal(merged, single)


def test_merged_buffers_are_freed_with_their_draws(fresh):
    """Catches merged vertex and index buffers that outlive the draws they were made from (a leak per
    rebuilt terrain in the lab's dynamic-blocks exercise)."""
    r = fresh
    scene = lit_terrain()
    r.render(scene, upload="static", draws=tuple(frame_draws(scene)))
    assert len(r._merged) == 1
    other = lit_terrain(shade="flat")
    r.render(other, upload="static", draws=tuple(frame_draws(other)))
    assert len(r._merged) == 1 and next(iter(r._merged.values()))[0][0].render_state.shademode == "flat"
    r.release_static()
    assert r._merged == {}
