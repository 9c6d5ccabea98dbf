"""Offscreen rendering (moderngl, EGL: works without a display or a GPU)."""

from fourdface.render.offscreen import RenderContextError, gl_context, render_textured_mesh

__all__ = ["RenderContextError", "gl_context", "render_textured_mesh"]
