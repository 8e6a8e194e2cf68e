"""Lab exercise 1 of "3D Game Programming 05", written with the device API as the lecture's C++ is:

    8x8, 16x16, 32x32, 64x64 격자로 구성된 Block을 정점들을 UP를 이용해서 Index 방식으로 화면에
    출력하시오. (Block의 Cell의 Width = 32; 높이 설정은 임의로 합니다.)

Each block is built once in NumPy (FVF vertices and 16-bit indices) and drawn every frame from user
memory with DrawIndexedPrimitiveUP, lit with SetLight / LightEnable / SetMaterial and the lecture's
tips. The frame is the shipped scene assets/scenes/lab/blocks_<shade>.toml, pixel for pixel.

    python -m app.exercises.blocks [-o blocks.png] [--shade flat|gouraud|perpixel]
    python -m app.exercises.blocks --window        # the lab's keys and camera (H lists them)
"""
from __future__ import annotations

import math
import sys

import numpy as np

from app.device import (D3DCLEAR_TARGET, D3DCLEAR_ZBUFFER, D3DFMT_INDEX16, D3DFVF_DIFFUSE, D3DFVF_NORMAL,
                        D3DFVF_XYZ, D3DLIGHT9, D3DLIGHT_DIRECTIONAL, D3DLIGHT_POINT, D3DLIGHT_SPOT, D3DMATERIAL9,
                        D3DPT_TRIANGLELIST, D3DRS_AMBIENT, D3DRS_LIGHTING, D3DRS_SHADEMODE, D3DRS_SPECULARENABLE,
                        D3DTS_PROJECTION, D3DTS_VIEW, TRUE, D3DXMatrixLookAtLH, D3DXMatrixPerspectiveFovLH, Device,
                        vertex_array)

CELL_WIDTH = 32.0                                     # Block의 Cell의 Width = 32
# struct Vertex { D3DXVECTOR3 p; D3DXVECTOR3 n; DWORD d; }: 28 bytes. Tip: lighting needs the normal.
FVF = D3DFVF_XYZ | D3DFVF_NORMAL | D3DFVF_DIFFUSE
CLEAR_COLOR = 0xFF303848                              # tip: not black, or you cannot tell if lighting works
CAMERA = ((2016.0, 3000.0, -900.0), (2016.0, 0.0, 1024.0), 58.0, 10.0, 8000.0)   # eye, at, fov_y°, near, far


class Waves:
    """The heights (of our choosing): y = A·sin(2πx/λx)·cos(2πz/λz), and the surface normal."""

    def __init__(self, amplitude: float, wavelength_x: float, wavelength_z: float):
        self.amplitude = amplitude
        self.kx, self.kz = 2 * np.pi / wavelength_x, 2 * np.pi / wavelength_z

    def height(self, x, z):
        return self.amplitude * np.sin(self.kx * x) * np.cos(self.kz * z)

    def normal(self, x, z):
        """Normalized (-∂y/∂x, 1, -∂y/∂z): taken from the surface, not from one block's triangles, so
        blocks that meet share their edge normals and the lighting has no seam."""
        dx = self.amplitude * self.kx * np.cos(self.kx * x) * np.cos(self.kz * z)
        dz = -self.amplitude * self.kz * np.sin(self.kx * x) * np.sin(self.kz * z)
        n = np.stack([-dx, np.ones_like(dx), -dz], axis=1)
        return n / np.linalg.norm(n, axis=1, keepdims=True)


class Block:
    """One grid block: (cells+1)² vertices and 2·cells² triangles, made once, drawn every frame."""

    def __init__(self, cells: int, x0: float, z0: float, ground: Waves, color):
        n = cells + 1                                 # vertices per side
        iz, ix = np.mgrid[0:n, 0:n]                   # vertex (ix, iz), row by row along +z
        x = x0 + ix.ravel() * CELL_WIDTH              # world coordinates: blocks that meet share
        z = z0 + iz.ravel() * CELL_WIDTH              # their edge vertices bit for bit
        y = ground.height(x, z)
        self.vertices = vertex_array(FVF, n * n)      # Vertex[(cells+1)*(cells+1)]
        self.vertices["position"] = np.stack([x, y, z], axis=1)
        self.vertices["normal"] = ground.normal(x, z)
        self.vertices["diffuse"] = color(y) if callable(color) else color   # D3DCOLOR 0xAARRGGBB
        # Two triangles per cell, clockwise seen from above, so D3DCULL_CCW (the default) keeps them:
        # v01 --- v11        (v00, v01, v11) and (v00, v11, v10)
        #  |   \   |
        # v00 --- v10   -> +x
        v00 = (iz[:-1, :-1] * n + ix[:-1, :-1]).ravel()
        v10, v01, v11 = v00 + 1, v00 + n, v00 + n + 1
        triangles = np.stack([v00, v01, v11, v00, v11, v10], axis=1)
        self.indices = triangles.reshape(-1).astype(np.uint16)   # WORD indices: D3DFMT_INDEX16

    def render(self, device: Device) -> None:
        device.DrawIndexedPrimitiveUP(D3DPT_TRIANGLELIST, 0, len(self.vertices), len(self.indices) // 3,
                                      self.indices, D3DFMT_INDEX16, self.vertices, self.vertices.itemsize)


def set_lights(device: Device) -> None:
    """The lecture's 프로그래밍 방법: fill a D3DLIGHT9, SetLight(i, &light), LightEnable(i, TRUE), turn
    lighting on, SetMaterial, and keep a little ambient so nothing is pitch black."""
    sun = D3DLIGHT9(Type=D3DLIGHT_DIRECTIONAL, Diffuse=(0.55, 0.55, 0.5, 1.0), Specular=(0.5, 0.5, 0.5, 1.0),
                    Ambient=(0.05, 0.05, 0.05, 1.0), Direction=(-0.4, -1.0, 0.5))
    lamp = D3DLIGHT9(Type=D3DLIGHT_POINT, Diffuse=(1.0, 0.55, 0.25, 1.0), Specular=(1.0, 0.7, 0.4, 1.0),
                     Position=(500.0, 220.0, 600.0), Range=1400.0, Attenuation0=0.6, Attenuation1=0.0015)
    spot = D3DLIGHT9(Type=D3DLIGHT_SPOT, Diffuse=(0.35, 0.6, 1.0, 1.0), Specular=(0.5, 0.7, 1.0, 1.0),
                     Position=(1500.0, 700.0, 1400.0), Direction=(0.0, -1.0, 0.0), Range=2500.0,
                     Attenuation0=1.0, Theta=0.7, Phi=1.1, Falloff=1.0)
    for i, light in enumerate((sun, lamp, spot)):
        device.SetLight(i, light)
        device.LightEnable(i, TRUE)
    device.SetRenderState(D3DRS_LIGHTING, TRUE)       # D3D9's default, said out loud
    device.SetMaterial(D3DMATERIAL9(Diffuse=(1.0, 1.0, 1.0, 1.0), Ambient=(1.0, 1.0, 1.0, 1.0),
                                    Specular=(0.6, 0.6, 0.6, 1.0), Power=24.0))
    device.SetRenderState(D3DRS_AMBIENT, 0x000F0F0F)  # tip: a minimum of brightness everywhere
    device.SetRenderState(D3DRS_SPECULARENABLE, TRUE)


def set_camera(device: Device, eye, at, fov_y_degrees: float, near: float, far: float) -> None:
    device.SetTransform(D3DTS_VIEW, D3DXMatrixLookAtLH(eye, at, (0.0, 1.0, 0.0)))
    device.SetTransform(D3DTS_PROJECTION, D3DXMatrixPerspectiveFovLH(
        math.radians(fov_y_degrees), device.width / device.height, near, far))


def render(device: Device, blocks: list):
    """One frame: Clear, BeginScene, one DrawIndexedPrimitiveUP per block, EndScene, Present."""
    device.Clear(0, None, D3DCLEAR_TARGET | D3DCLEAR_ZBUFFER, CLEAR_COLOR, 1.0, 0)
    device.BeginScene()
    for block in blocks:
        block.render(device)
    device.EndScene()
    return device.Present()


def create_blocks() -> list:
    """The four blocks side by side (each 8 cells apart), every one 32 units per cell."""
    ground = Waves(amplitude=60.0, wavelength_x=600.0, wavelength_z=450.0)
    return [Block(8, 0.0, 0.0, ground, 0xFFC08060), Block(16, 320.0, 0.0, ground, 0xFF80C060),
            Block(32, 896.0, 0.0, ground, 0xFF6090D0), Block(64, 1984.0, 0.0, ground, 0xFFD0D0D0)]


def setup(device: Device, shade: int, camera=CAMERA) -> None:
    """The states that stay the same every frame: set once, as a D3D9 program does after CreateDevice."""
    set_lights(device)
    device.SetRenderState(D3DRS_SHADEMODE, shade)     # D3DSHADE_FLAT, D3DSHADE_GOURAUD, ...
    device.SetFVF(FVF)
    set_camera(device, *camera)


def main(argv=None) -> int:
    from .run import run_exercise
    return run_exercise("blocks", __doc__, setup, create_blocks, CAMERA, render, argv)


if __name__ == "__main__":
    sys.exit(main())
