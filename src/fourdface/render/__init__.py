"""Offscreen rendering (moderngl, EGL: works without a display or a GPU).

- :mod:`.gl`: the rendering core every renderer of the library draws through: the one
  headless context, shared shader programs (the textured-mesh program), offscreen
  targets, the orthographic and pinhole cameras.
- :mod:`.offscreen`: a textured mesh through an orthographic camera (figures), and the
  piecewise-affine texture warp of the UTM and registered texture maps.
- :mod:`.scene`: registered frames with a fixed camera and light (stimuli, videos).
- :mod:`.video`: frames to MP4.

The core depends on numpy, scipy, moderngl and :mod:`fourdface.mesh.geometry` only.
"""

from fourdface.render.gl import OrthoCamera, RenderContextError, gl_context
from fourdface.render.offscreen import render_textured_mesh, render_view, warp_triangles

__all__ = [
    "OrthoCamera",
    "RenderContextError",
    "gl_context",
    "render_textured_mesh",
    "render_view",
    "warp_triangles",
]
