"""Hostile inputs and signals (issue 14): nothing lost, nothing hung, no traceback.

Every case asserts "no traceback" on stderr and "nothing lost" on the files. In-process through
app.cli.main where that is faithful; a subprocess where the case is about the process itself (signals,
memory limits, a FIFO, file names that are not UTF-8).
"""
from __future__ import annotations

import os
import signal
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from app import cli
from app.resources import ROOT, SCENE_DIR

POINT = SCENE_DIR / "lights" / "point.toml"
ISLAND = SCENE_DIR / "lab" / "heightmap_gouraud.toml"
SMALL = "[target]\nwidth = 16\nheight = 12\nclear = 0xFF336699\n"


def run(*args, capsys):
    rc = cli.main([str(a) for a in args])
    out = capsys.readouterr()
    assert "Traceback" not in out.err, out.err
    return rc, out.out, out.err


def one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    return lines[0]


def app_process(*args, timeout=120, **kw):
    return subprocess.run([sys.executable, "-m", "app", *map(str, args)], cwd=ROOT, capture_output=True,
                          text=True, timeout=timeout, **kw)


def png_header_only(path: Path, width: int, height: int, bit_depth: int = 8, color_type: int = 0) -> None:
    """A tiny PNG that claims width x height (the data is one short row): what a decompression bomb looks
    like before it is decoded."""
    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    ihdr = struct.pack(">IIBBBBB", width, height, bit_depth, color_type, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", zlib.compress(b"\0" * 64))
                     + chunk(b"IEND", b""))


def png16_rgb(path: Path, rgb: np.ndarray) -> None:
    """A 16-bit RGB PNG (Pillow cannot write one)."""
    h, w, _ = rgb.shape
    raw = b"".join(b"\0" + rgb[y].astype(">u2").tobytes() for y in range(h))

    def chunk(t, d):
        return struct.pack(">I", len(d)) + t + d + struct.pack(">I", zlib.crc32(t + d) & 0xFFFFFFFF)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 16, 2, 0, 0, 0))
                     + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def heightmap_scene(tmp_path, image_name="h.png") -> Path:
    text = ISLAND.read_text().replace('image = "../../heightmaps/island.png"', f'image = "{image_name}"')
    assert f'image = "{image_name}"' in text
    p = tmp_path / "island.toml"
    p.write_text(text)
    return p


# --- data loss ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("command", ["render", "reference"])
@pytest.mark.parametrize("how", ["same path", "dot-dot", "symlink", "hard link"])
def test_output_that_is_the_scene_is_refused(tmp_path, lit_scene, capsys, command, how):
    before = lit_scene.read_bytes()
    if how == "same path":
        out = lit_scene
    elif how == "dot-dot":
        (tmp_path / "sub").mkdir()
        out = tmp_path / "sub" / ".." / lit_scene.name
    elif how == "symlink":
        out = tmp_path / "link.png"
        out.symlink_to(lit_scene)
    else:
        out = tmp_path / "hard.png"
        os.link(lit_scene, out)
    rc, _, err = run(command, lit_scene, "-o", out, capsys=capsys)
    # a .toml name is no image name: refused for that first, before the scene is read
    why = "cannot write a .toml image" if out.suffix == ".toml" else "is the input"
    assert rc == 2 and why in one_error_line(err)
    assert lit_scene.read_bytes() == before


def test_output_that_is_the_height_map_is_refused(tmp_path, capsys):
    Image.fromarray(np.full((9, 9), 128, np.uint8)).save(tmp_path / "h.png")
    before = (tmp_path / "h.png").read_bytes()
    rc, _, err = run("render", heightmap_scene(tmp_path), "-o", tmp_path / "h.png", capsys=capsys)
    assert rc == 2 and "is the input" in one_error_line(err)
    assert (tmp_path / "h.png").read_bytes() == before


@pytest.mark.parametrize("which", ["a", "b"])
def test_diff_output_that_is_an_input_is_refused(tmp_path, capsys, which):
    for name in "ab":
        Image.fromarray(np.full((4, 4, 4), 200, np.uint8)).save(tmp_path / f"{name}.png")
    before = (tmp_path / f"{which}.png").read_bytes()
    rc, _, err = run("diff", tmp_path / "a.png", tmp_path / "b.png", "-o", tmp_path / f"{which}.png",
                     capsys=capsys)
    assert rc == 2 and "is the input" in one_error_line(err)
    assert (tmp_path / f"{which}.png").read_bytes() == before


def test_shots_whose_output_is_a_scene_or_its_height_map_is_refused(tmp_path, capsys):
    Image.fromarray(np.full((9, 9), 128, np.uint8)).save(tmp_path / "island.png")
    scene = heightmap_scene(tmp_path, "island.png")      # shots would write tmp/island.png over it
    named_png = tmp_path / "x.png"                        # a scene file whose output is itself
    named_png.write_text(SMALL)
    before = {p: p.read_bytes() for p in (scene, named_png, tmp_path / "island.png")}
    for scenes in ([scene], [named_png]):
        rc, out, err = run("shots", *scenes, "-o", tmp_path, capsys=capsys)
        assert rc == 2 and "is the input" in one_error_line(err) and out == ""
    assert {p: p.read_bytes() for p in before} == before


@pytest.mark.parametrize("node", ["/dev/null", "fifo"])
def test_output_that_is_not_a_regular_file_is_refused(tmp_path, lit_scene, capsys, node):
    if node == "fifo":
        node = tmp_path / "out.png"
        os.mkfifo(node)
    rc, _, err = run("render", lit_scene, "-o", node, capsys=capsys)
    assert rc == 2 and "not a regular file" in one_error_line(err)
    assert not Path(node).is_file()            # still the device / FIFO


def test_symlinked_output_writes_through_the_link(tmp_path, lit_scene, capsys):
    real = tmp_path / "real.png"
    real.write_bytes(b"old")
    link = tmp_path / "link.png"
    link.symlink_to(real)
    rc, _, _ = run("render", lit_scene, "-o", link, "-q", capsys=capsys)
    assert rc == 0 and link.is_symlink() and Image.open(real).format == "PNG"


# --- signals and temporary files --------------------------------------------------------------------------

def temporaries(folder: Path) -> list:
    return sorted(p.name for p in folder.rglob(".*.tmp"))


def test_a_signal_during_a_write_leaves_no_temporary(tmp_path):
    from app import files
    from app.cli import Terminated

    def interrupted(f):
        f.write(b"half a PNG")
        raise Terminated()
    with pytest.raises(Terminated):
        files._atomic(tmp_path / "x.png", interrupted)
    assert temporaries(tmp_path) == [] and not (tmp_path / "x.png").exists()


def ctrl_c_as_a_terminal_sends_it():
    """For a child that must get SIGINT: a shell's background job (`cmd &`, nohup) starts with SIGINT
    ignored, and Python then leaves it ignored, so a suite run that way would see no Ctrl+C at all."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


# Runs `shots` in a child whose PNG encoder signals its own process half-way through the third write:
# the signal arrives exactly while a temporary file exists.
SIGNAL_MID_WRITE = """
import os, signal, sys
from PIL import PngImagePlugin
real, count = PngImagePlugin._save, [0]
def save(im, fp, filename, *a, **k):
    count[0] += 1
    if count[0] == 3:
        fp.write(b"partial")
        signal.raise_signal(signal.{sig})   # to this thread: handled before the next line
    return real(im, fp, filename, *a, **k)
PngImagePlugin._save = save
from PIL import Image
Image.SAVE["PNG"] = save
from app import cli
sys.exit(cli.main(sys.argv[1:]))
"""


@pytest.mark.slow
@pytest.mark.parametrize("sig, code, words", [("SIGTERM", 143, "terminated"), ("SIGINT", 130, "interrupted")])
def test_signal_during_shots_ends_with_one_line_and_no_temporary(tmp_path, sig, code, words):
    out = tmp_path / "out"
    scenes = sorted((SCENE_DIR / "lights").glob("*.toml"))
    p = subprocess.run([sys.executable, "-c", SIGNAL_MID_WRITE.replace("{sig}", sig), "shots", *scenes, "-o",
                        out, "-q", "--width", "32", "--height", "24"], cwd=ROOT, capture_output=True, text=True,
                       timeout=120, preexec_fn=ctrl_c_as_a_terminal_sends_it)
    assert p.returncode == code, p.stderr
    assert p.stderr.strip() == f"error: {words} ({'SIGTERM' if sig == 'SIGTERM' else 'Ctrl+C'})"
    assert temporaries(out) == []
    assert len(list(out.rglob("*.png"))) == 2          # the two scenes before the signal are complete


@pytest.mark.slow
@pytest.mark.parametrize("sig, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_signal_during_start_up_is_one_line(sig, code):
    # The signal arrives while NumPy is being imported, long before the parser exists.
    hook = ("import builtins, os, signal, runpy\n"
            "real = builtins.__import__\n"
            "def imp(name, *a, **k):\n"
            "    if name == 'numpy':\n"
            f"        signal.raise_signal(signal.{sig})   # to this thread: handled before the next line\n"
            "    return real(name, *a, **k)\n"
            "builtins.__import__ = imp\n"
            "runpy.run_module('app', run_name='__main__')\n")
    p = subprocess.run([sys.executable, "-c", hook, "explain", POINT], cwd=ROOT, capture_output=True, text=True,
                       timeout=60, preexec_fn=ctrl_c_as_a_terminal_sends_it)
    assert p.returncode == code and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and p.stdout == ""


# --- hangs and memory --------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["fifo", "/dev/zero"])
def test_scene_that_is_not_a_regular_file_is_refused_at_once(tmp_path, kind):
    path = kind
    if kind == "fifo":
        path = tmp_path / "scene.toml"
        os.mkfifo(path)
    p = app_process("render", path, "-o", tmp_path / "x.png", timeout=30)
    assert p.returncode == 2 and "is not a regular file" in one_error_line(p.stderr)
    assert not (tmp_path / "x.png").exists()


def test_scene_over_the_size_limit_is_refused(tmp_path, capsys):
    from app.scene.reader import SCENE_SIZE_LIMIT
    big = tmp_path / "big.toml"
    with open(big, "wb") as f:               # sparse: no disk, no time
        f.truncate(SCENE_SIZE_LIMIT + 1)
    rc, _, err = run("explain", big, capsys=capsys)
    assert rc == 2 and f"at most {SCENE_SIZE_LIMIT} bytes" in one_error_line(err)


@pytest.mark.parametrize("side, words", [(13370, "178756900 pixels"),     # past Pillow's own bomb warning
                                         (5000, "5000x5000 pixels")])       # past ours only
def test_height_map_bomb_is_refused_from_its_header(tmp_path, side, words):
    png_header_only(tmp_path / "h.png", side, side)
    p = app_process("render", heightmap_scene(tmp_path), "-o", tmp_path / "x.png", "-q", timeout=60)
    line = one_error_line(p.stderr)
    assert p.returncode == 2 and words in line and "at most 16777216" in line
    assert "DecompressionBomb" not in p.stderr and not (tmp_path / "x.png").exists()


@pytest.mark.parametrize("mode, words", [("RGB", "an RGB colour"), ("RGBA", "an RGBA colour"),
                                         ("P", "a paletted colour"), ("RGB16", "an RGB colour"),
                                         ("LA", "a grayscale-with-alpha")])
def test_colour_height_maps_are_refused(tmp_path, capsys, mode, words):
    """In words, not Pillow's mode letters (bug: "is a P image", "is a LA image")."""
    if mode == "RGB16":
        png16_rgb(tmp_path / "h.png", np.full((9, 9, 3), 40000, np.uint16))
    elif mode == "P":
        im = Image.new("P", (9, 9))
        im.putpalette([255, 0, 0, 0, 255, 0])      # red and green entries: a colour palette
        im.save(tmp_path / "h.png")
    else:
        Image.new(mode, (9, 9)).save(tmp_path / "h.png")
    rc, _, err = run("explain", heightmap_scene(tmp_path), capsys=capsys)
    line = one_error_line(err)
    assert rc == 2 and "[heightfield] image" in line and f"is {words} image; a height map must be grayscale" in line


def test_one_bit_and_grey_palette_height_maps_read_as_the_grayscale_they_are(tmp_path):
    """A 1-bit image is heights 0 and 1; a paletted image whose entries are greys is those greys (bug:
    both refused as "a 1 image" / "a P image", though they show nothing but grey)."""
    from app.scene.heightfield import read_heightmap
    bits = np.zeros((3, 4), bool)
    bits[1, 2] = True
    Image.fromarray(bits).save(tmp_path / "bits.png")
    assert Image.open(tmp_path / "bits.png").mode == "1"
    np.testing.assert_array_equal(read_heightmap(tmp_path / "bits.png"), bits.astype(float))
    im = Image.new("P", (2, 2))
    im.putpalette([0, 0, 0, 51, 51, 51, 255, 255, 255])     # black, 20% grey, white
    im.putdata([0, 1, 2, 1])
    im.save(tmp_path / "grey.png")
    assert Image.open(tmp_path / "grey.png").mode == "P"
    np.testing.assert_allclose(read_heightmap(tmp_path / "grey.png"), [[0.0, 0.2], [1.0, 0.2]])


@pytest.mark.slow
def test_reference_that_cannot_fit_in_memory_is_refused_before_it_starts(tmp_path):
    import resource

    def cap():                                      # 3 GiB of address space for the child
        resource.setrlimit(resource.RLIMIT_AS, (3 << 30, 3 << 30))
    for command in (["reference", POINT, "-o", tmp_path / "r.png"], ["check", POINT]):
        p = app_process(*command, "--width", "8192", "--height", "8192", preexec_fn=cap, timeout=60)
        line = one_error_line(p.stderr)
        assert p.returncode == 2 and "GiB" in line and "smaller --width/--height" in line
    assert not (tmp_path / "r.png").exists()


def test_out_of_memory_anywhere_is_one_line(lit_scene, tmp_path, capsys, monkeypatch):
    import app.reference as reference

    def no_memory(*a, **k):
        raise MemoryError()
    monkeypatch.setattr(reference, "render", no_memory)
    rc, _, err = run("reference", lit_scene, "-o", tmp_path / "r.png", capsys=capsys)
    assert rc == 2 and "out of memory" in one_error_line(err) and not (tmp_path / "r.png").exists()


@pytest.mark.parametrize("command", ["render", "check"])
def test_gl_failure_is_exit_3_with_one_line(lit_scene, tmp_path, capsys, monkeypatch, command):
    import moderngl

    from app.gl.renderer import Renderer

    def incomplete(self, *a, **k):
        raise moderngl.Error("the framebuffer is not complete (GL_FRAMEBUFFER_INCOMPLETE_ATTACHMENT)")
    monkeypatch.setattr(Renderer, "render", incomplete)
    monkeypatch.setattr(Renderer, "render_with_coverage", incomplete)
    args = [command, lit_scene] + (["-o", tmp_path / "x.png"] if command == "render" else [])
    rc, _, err = run(*args, "--backend", "egl", capsys=capsys)
    assert rc == 3 and one_error_line(err) == ("error: OpenGL: the framebuffer is not complete "
                                               "(GL_FRAMEBUFFER_INCOMPLETE_ATTACHMENT)")


# --- parser edges ------------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, words", [
    ("x = " + "9" * 5000 + "\n", "an integer literal has more than"),
    ("a = " + "[" * 3000 + "]" * 3000 + "\n", "nested too deeply"),
    ("a = " + "{ b = " * 3000 + "1" + " }" * 3000 + "\n", "nested too deeply"),
])
def test_every_toml_failure_is_one_line(tmp_path, capsys, text, words):
    p = tmp_path / "s.toml"
    p.write_text(text)
    rc, _, err = run("explain", p, capsys=capsys)
    assert rc == 2 and words in one_error_line(err) and "malformed TOML" in err


@pytest.mark.parametrize("text, shown", [
    ('[target]\n"wi\\nd\\u001b[31mth" = 3\n', r"[target] 'wi\nd\x1b[31mth': unknown key"),
    ('[render_state]\nshademode = "go\\u001b[31m\\nraud"\n', r"got 'go\x1b[31m\nraud'"),
])
def test_keys_and_strings_with_control_characters_are_quoted(tmp_path, capsys, text, shown):
    p = tmp_path / "s.toml"
    p.write_text(text)
    rc, _, err = run("explain", p, capsys=capsys)
    line = one_error_line(err)
    assert rc == 2 and "\x1b" not in err and shown in line


def test_a_byte_order_mark_is_accepted(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_bytes(b"\xef\xbb\xbf" + SMALL.encode())
    rc, out, _ = run("explain", p, capsys=capsys)
    assert rc == 0 and "target: 16x12, clear 0xFF336699" in out


def test_a_scene_file_name_that_is_not_utf8_prints_escaped(tmp_path):
    folder = os.fsencode(tmp_path)
    name = folder + b"/sc\xffene.toml"
    with open(name, "wb") as f:
        f.write(SMALL.encode())
    out = folder + b"/out\xfe.png"
    p = subprocess.run([sys.executable, "-m", "app", "render", name, "-o", out], cwd=ROOT, capture_output=True,
                       timeout=120, env={**os.environ, "PYTHONIOENCODING": "utf-8"})
    assert p.returncode == 0, p.stderr
    assert rb"sc\xffene.toml -> " in p.stdout and b"Traceback" not in p.stderr
    assert Image.open(out).size == (16, 12)


# --- diff at 16 bits ---------------------------------------------------------------------------------------

def gray16(path, value):
    Image.fromarray(np.full((6, 8), value, np.uint16)).save(path)
    assert Image.open(path).mode.startswith("I")


def test_16_bit_against_the_same_picture_at_8_bits_matches(tmp_path, capsys):
    gray16(tmp_path / "a16.png", 128 * 257)                       # 32896 is 128 at 8 bits exactly
    Image.fromarray(np.full((6, 8), 128, np.uint8)).save(tmp_path / "b8.png")
    rc, out, _ = run("diff", tmp_path / "a16.png", tmp_path / "b8.png", capsys=capsys)
    assert rc == 0 and out.strip() == ("max difference: 0, differing pixels: 0 "
                                       "(compared at 8 bits per channel (A scaled from 16 bits))")


def test_16_bit_mid_grey_against_white_differs_at_16_bits(tmp_path, capsys):
    gray16(tmp_path / "grey.png", 32768)
    gray16(tmp_path / "white.png", 65535)
    rc, out, _ = run("diff", tmp_path / "grey.png", tmp_path / "white.png", "-o", tmp_path / "d.png",
                     capsys=capsys)
    assert rc == 1 and out.splitlines() == ["max difference: 32767, differing pixels: 48 "
                                            "(compared at 16 bits per channel)", f"heat map -> {tmp_path / 'd.png'} (8x6)"]
    heat = np.asarray(Image.open(tmp_path / "d.png"))
    # 128 levels at 8 bits: past yellow (16) towards white, never the grey of "no difference"
    assert heat.dtype == np.uint8 and np.all(heat[..., :2] == 255) and np.all(heat[..., 2] > 0)


def test_lab_screenshot_that_is_the_scene_is_refused(lit_scene, capsys):
    before = lit_scene.read_bytes()
    link = lit_scene.with_name("shot.png")
    link.symlink_to(lit_scene)
    rc, _, err = run("lab", lit_scene, "--frames", "1", "--screenshot", link, capsys=capsys)
    assert rc == 2 and "is the input" in one_error_line(err) and lit_scene.read_bytes() == before
