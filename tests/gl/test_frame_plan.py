"""No per-frame overhead for an unchanged frame: the frame is planned once (programs, vertex arrays, block
bytes, raster states), vertex arrays are made once per program and buffers, uniform blocks are written
only when their bytes change, and per-draw upload still copies the user's vertices on every draw."""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from app.gl.renderer import Renderer
from app.resources import ROOT
from app.scene import frame_draws, load_scene, parse_scene
from app.plan.options import DrawOptions

TERRAIN = ROOT / "assets" / "scenes" / "lab" / "terrain_gouraud.toml"


def small_terrain():
    return load_scene(TERRAIN).with_size(64, 48)


def test_an_unchanged_frame_is_planned_once_and_makes_no_vertex_arrays(fresh, monkeypatch):
    """Catches a renderer that rebuilds keys, blocks or VAOs every frame (what the old one did: a VAO made
    and released for every draw of every frame)."""
    r = fresh
    scene = small_terrain()
    draws = frame_draws(scene)
    first = r.render(scene, DrawOptions(upload="static"), draws=draws)
    plans, vaos = [], []
    real_plan, real_vao = r.plan_frame, r.ctx.vertex_array
    monkeypatch.setattr(r, "plan_frame", lambda *a, **k: plans.append(1) or real_plan(*a, **k))
    monkeypatch.setattr(r.ctx, "vertex_array", lambda *a, **k: vaos.append(1) or real_vao(*a, **k))
    for _ in range(5):
        img = r.render(scene, DrawOptions(upload="static"), draws=draws)
    assert plans == [] and vaos == []
    assert np.array_equal(img, first)
    # another scene with the same variants (a new object, other light colours) is planned again, once,
    # and reuses the vertex arrays of the same programs and buffers
    other = replace(scene, lights=tuple(replace(s, light=replace(s.light, diffuse=(0.5, 0.5, 0.5, 1.0)))
                                        for s in scene.lights))
    r.render(other, DrawOptions(upload="static"), draws=draws)
    r.render(other, DrawOptions(upload="static"), draws=draws)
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
    r.render(scene, DrawOptions(upload="static"), draws=draws)
    for entry in r._blocks.values():
        entry.buffer = CountingBuffer(entry.buffer)
    for _ in range(3):
        r.render(scene, DrawOptions(upload="static"), draws=draws)
    assert sum(e.buffer.writes for e in r._blocks.values()) == 0
    brighter = replace(scene, lights=tuple(replace(s, light=replace(s.light, diffuse=(1.0, 1.0, 1.0, 1.0)))
                                           for s in scene.lights))
    img = r.render(brighter, DrawOptions(upload="static"), draws=draws)
    writes = {k: e.buffer.writes for k, e in r._blocks.items()}
    assert sum(w for k, w in writes.items() if k[0] == "lights") >= 1
    assert sum(w for k, w in writes.items() if k[0] == "draw") == 0      # transforms and material: unchanged
    other = Renderer(r.ctx)
    assert np.array_equal(img, other.render(brighter, DrawOptions(upload="static"), draws=frame_draws(brighter)))
    other.release()
    assert not np.array_equal(img, r.render(scene, DrawOptions(upload="static"), draws=draws))


def test_scenes_alternating_over_the_same_draws_each_get_their_own_values(fresh):
    """The bench alternates configurations frame by frame; each frame must be its own scene's, whatever the
    last frame left in the shared blocks and state."""
    r = fresh
    scene = small_terrain()
    draws = frame_draws(scene)
    flat = replace(scene, lights=scene.lights[:1])
    want = {id(s): Renderer(r.ctx) for s in (scene, flat)}
    refs = {k: w.render(s, DrawOptions(upload="static"), draws=draws) for (k, w), s in zip(want.items(), (scene, flat))}
    for w in want.values():
        w.release()
    for _ in range(3):
        for s in (scene, flat):
            assert np.array_equal(r.render(s, DrawOptions(upload="static"), draws=draws), refs[id(s)])
            assert np.array_equal(r.render(s, DrawOptions(upload="static", uber=True), draws=draws), refs[id(s)])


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
    red = r.render(scene, DrawOptions(upload="up"), draws=draws)
    draws[0].vertices["diffuse"][:] = 0xFF00FF00
    green = r.render(scene, DrawOptions(upload="up"), draws=draws)
    covered = red[..., 3] == 255
    assert covered.any()
    assert (red[covered][:, :3] == (255, 0, 0)).all() and (green[covered][:, :3] == (0, 255, 0)).all()
    static = r.render(scene, DrawOptions(upload="static"), draws=draws)
    draws[0].vertices["diffuse"][:] = 0xFF0000FF
    assert np.array_equal(r.render(scene, DrawOptions(upload="static"), draws=draws), static)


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


MATERIALS = ROOT / "assets" / "scenes" / "lab" / "blocks_materials.toml"


def test_a_frame_with_per_draw_state_still_replays_its_plan(fresh, monkeypatch):
    """Per-draw materials and lights must not defeat the plan: the unchanged frame is planned once and
    writes no uniform block again. Catches a plan keyed on (or a resolver returning) new objects per frame."""
    r = fresh
    scene = load_scene(MATERIALS).with_size(80, 60)
    draws = frame_draws(scene)
    first = r.render(scene, DrawOptions(upload="static"), draws=draws)
    plans = []
    real_plan = r.plan_frame
    monkeypatch.setattr(r, "plan_frame", lambda *a, **k: plans.append(1) or real_plan(*a, **k))
    writes = [CountingBuffer(entry.buffer) for entry in r._blocks.values()]
    for entry, counting in zip(r._blocks.values(), writes):
        entry.buffer = counting
    for _ in range(3):
        assert np.array_equal(r.render(scene, DrawOptions(upload="static"), draws=draws), first)
    assert plans == [] and sum(w.writes for w in writes) == 0


def test_blocks_share_their_uniform_buffers_only_when_their_bytes_are_the_same(fresh):
    """The four blocks of blocks_materials have four materials: four Draw blocks. With
    one material (a block's own equal to its neighbour's), the buffer is shared again. Catches per-draw
    materials dropped from the Draw block (one shared block: every block the same colour) and sharing
    defeated by per-draw state that does not differ."""
    r = fresh
    scene = load_scene(MATERIALS).with_size(80, 60)
    keys = lambda s: [tuple(k for _, k, _ in step.blocks) for step in r.plan(s, DrawOptions(upload="static")).steps]
    ks = keys(scene)
    assert len({k[1] for k in ks}) == 4
    same = replace(scene, items=tuple(replace(b, material=scene.items[0].material) for b in scene.items))
    assert len({k[1] for k in keys(same)}) == 1
