"""`shots`' gallery: DIR/index.html, every scene of the batch as a thumbnail linking to its PNG, with
what it shows (the first sentence of the file's opening comment), its size, shade modes, lights and
shader variants, and every failed scene with its one-line error.

The shipped scenes come in the order a reader meets them: the lab (the lecture's exercise) first, then
one of each light, the render states, and the hard cases; other scenes follow in the order given.
Scenes are named by their path under the scenes folder (a scene from elsewhere by its path relative to
the working folder, or its file name), never by an absolute path: a gallery uploaded from CI must not
show the runner's home folder. The page uses relative links and inline CSS only, so the folder can be
moved, uploaded as a CI artifact and opened anywhere.
"""
from __future__ import annotations

import html
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

from ..files import shown, write_text
from ..resources import SCENE_DIR
from ..scene import description

THUMB_WIDTH = 240
GROUPS = ("lab", "lights", "states", "hard")      # the shipped scenes' folders, in the gallery's order
_CSS = """body{font:14px sans-serif;background:#222;color:#ddd;margin:1em}
a{color:#8cf}h1{font-size:20px}.grid{display:flex;flex-wrap:wrap;gap:14px}
figure{margin:0;width:%dpx;background:#2c2c2c;padding:6px;border-radius:4px}
figure img{display:block;max-width:100%%;height:auto;border:1px solid #555;background:#000}
img.up{image-rendering:pixelated}
figcaption{margin-top:4px;word-wrap:break-word}dl{margin:4px 0 0;font-size:12px}
dt{color:#999;float:left;clear:left;width:5.5em}dd{margin-left:5.5em}code{font-size:11px;word-break:break-all}
.failed{background:#422;border:1px solid #a44;padding:6px 10px;border-radius:4px}.failed li{margin:3px 0}
.small{color:#999;font-size:12px}.what{margin:4px 0;font-size:12px}""" % THUMB_WIDTH


@dataclass(frozen=True)
class Shot:
    """One scene of the batch: rendered (png set) or failed (error set)."""
    name: str                       # the PNG's path below the folder, without .png
    scene: str                      # the scene file, as scene_label() names it
    png: str = ""                   # the PNG's path below the folder ('' when it failed)
    size: tuple = (0, 0)            # width, height
    shade_modes: tuple = ()         # D3DRS_SHADEMODE of the draws, first use first
    lights: tuple = ()              # enabled light types, in slot order
    lit: bool = True                # some draw has lighting on
    variants: tuple = ()            # (VariantKey.label, (draw, ...)), first use first
    error: str = ""
    description: str = ""           # what the scene shows, from the file's opening comment
    group: int = len(GROUPS)        # its place in the gallery: GROUPS' index, or after them
    per_draw: tuple = ()            # (draw, what it has of its own: "material", "lights", ...), file order
    page: str = ""                  # the scene's web page below the folder (shots --web), '' if none


def group(scene_file) -> int:
    """GROUPS' index of the scenes-folder folder holding scene_file; len(GROUPS) for any other."""
    try:
        top = Path(scene_file).absolute().relative_to(SCENE_DIR.absolute()).parts[0]
    except (ValueError, IndexError):
        return len(GROUPS)
    return GROUPS.index(top) if top in GROUPS else len(GROUPS)


def scene_label(scene_file) -> str:
    """'lab/terrain_gouraud.toml' for a shipped scene; a scene from elsewhere by its path relative to
    the working folder, else by its file name: never an absolute path."""
    path = Path(scene_file).absolute()
    for base in (SCENE_DIR, Path.cwd()):
        try:
            return path.relative_to(Path(base).absolute()).as_posix()
        except ValueError:
            pass
    return path.name


def rendered(name: str, scene_file, png: Path, scene, draws, labels) -> Shot:
    """A rendered scene; labels[i] names what the renderer drew draws[i] with (a shader variant key)."""
    groups: dict = {}
    for d, label in zip(draws, labels):
        groups.setdefault(label, []).append(d.where)
    return Shot(name=name, scene=scene_label(scene_file), description=description(scene_file),
                group=group(scene_file), png=png.as_posix(),
                size=(scene.target.width, scene.target.height),
                shade_modes=tuple(dict.fromkeys(d.render_state.shademode for d in draws)),
                lights=tuple(s.light.type for s in scene.enabled_lights),
                lit=any(d.render_state.lighting for d in draws),
                variants=tuple((label, tuple(w)) for label, w in groups.items()),
                per_draw=tuple((d.where, own_state(scene, d)) for d in draws if own_state(scene, d)))


def own_state(scene, draw) -> str:
    """What `draw` has of its own besides World and render states: 'material, lights', or ''."""
    at, frame = scene.state_at(draw), scene.frame_state
    if at is frame:
        return ""
    return ", ".join(name for name, same in (
        ("material", at.material == frame.material), ("lights", at.lights == frame.lights),
        ("view", at.view is frame.view), ("projection", at.projection is frame.projection)) if not same)


def failed(name: str, scene_file, error: str) -> Shot:
    """A scene that did not render; its error names the file by scene_label(), as its card would."""
    label = scene_label(scene_file)
    return Shot(name=name, scene=label, error=error.replace(shown(scene_file), label), group=group(scene_file))


def gallery_order(shots) -> list:
    """The lab, lights, states and hard scenes of the scenes folder first, in that order; the rest after,
    each group in the order given."""
    return sorted(shots, key=lambda s: s.group)


def lights_text(shot: Shot) -> str:
    """'3: 1 directional, 1 point, 1 spot', 'none', with '(lighting off)' when no draw is lit."""
    counts = Counter(shot.lights)
    text = (f"{len(shot.lights)}: " + ", ".join(f"{n} {t}" for t, n in counts.items())) if shot.lights else "none"
    return text if shot.lit else f"{text} (lighting off)"


def _figure(s: Shot) -> str:
    e = html.escape
    w, h = s.size
    th = max(1, round(h * THUMB_WIDTH / w))
    pixelated = ' class="up"' if w < THUMB_WIDTH else ""   # small frames scaled up, pixels kept sharp
    href = e(quote(s.png))
    variants = "".join(f"<dd><code>{e(label)}</code> ({e(', '.join(wheres))})</dd>" for label, wheres in s.variants)
    return (f'<figure><a href="{href}"><img src="{href}"{pixelated} width="{THUMB_WIDTH}" height="{th}" '
            f'loading="lazy" alt="{e(s.name)}"></a><figcaption><a href="{href}">{e(s.name)}</a>'
            + (f'<p class="what">{e(s.description)}</p>' if s.description else "")
            + f'<div class="small">{e(s.scene)}</div><dl>'
            f"<dt>size</dt><dd>{w}x{h}</dd>"
            f"<dt>shade</dt><dd>{e(', '.join(s.shade_modes)) or 'no draws'}</dd>"
            f"<dt>lights</dt><dd>{e(lights_text(s))}</dd>"
            + (f"<dt>per draw</dt>" + "".join(f"<dd>{e(w)}: its own {e(what)}</dd>" for w, what in s.per_draw)
               if s.per_draw else "") +
            f"<dt>variants</dt>{variants or '<dd>none</dd>'}"
            + (f'<dt>web</dt><dd><a href="{e(quote(s.page))}">interactive page</a> (WebGL2)</dd>' if s.page else "")
            + "</dl></figcaption></figure>")


def gallery_html(shots, title: str = "shots", note: str = "") -> str:
    """The page: a summary, the failed scenes with their errors, then a thumbnail per rendered scene."""
    e = html.escape
    shots = gallery_order(shots)
    ok = [s for s in shots if not s.error]
    bad = [s for s in shots if s.error]
    head = f"{len(ok)} of {len(shots)} scenes rendered" + (f", {len(bad)} failed" if bad else "")
    failures = ""
    if bad:
        items = "".join(f"<li><b>{e(s.name)}</b>: {e(s.error)}</li>" for s in bad)   # the error names the file
        failures = f'<div class="failed"><h2>failed</h2><ul>{items}</ul></div>'
    return (f"<!doctype html><html><head><meta charset=utf-8><title>{e(title)}: {e(head)}</title>"
            f"<style>{_CSS}</style></head><body><h1>{e(head)}</h1>"
            + (f'<p class="small">{e(note)}</p>' if note else "")
            + failures + '<div class="grid">' + "".join(_figure(s) for s in ok) + "</div></body></html>\n")


def write_gallery(folder, shots, note: str = "") -> Path:
    """folder/index.html, written atomically; PNG paths in `shots` are relative to `folder`."""
    return write_text(Path(folder) / "index.html", gallery_html(shots, note=note))
