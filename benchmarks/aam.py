"""Time and peak memory of the streaming AAM build, and render speed (issue #7).

Writes ``--frames`` registered-frame files (NPZ shape + PNG texture map, as the
registration stage does) of a random but low-rank face-like data set into a temporary
folder: a ``--side`` x ``--side`` grid of vertices (``side^2`` vertices; 55 gives ~3000, the
``default`` preset's mask size) deformed by ``--rank`` latent factors plus noise, and
``--texture`` squared texture maps driven by the same factors. Then, in a child process
(so its peak resident memory is its own), builds the AAM from disk with
:class:`fourdface.stages.model.RegisteredFrames` and reports wall time, peak RSS, the modes
kept and the held-out reconstruction error; finally renders unprojected frames with the
fixed-camera renderer and reports frames per second.

    python benchmarks/aam.py --frames 2000 [--side 55] [--texture 256] [--rank 40]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import resource
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np


def grid(side: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    u, v = np.meshgrid(np.linspace(0, 1, side), np.linspace(0, 1, side))
    uv = np.stack([u.ravel(), v.ravel()], axis=1)
    z = 40.0 * np.exp(-((u - 0.5) ** 2 + (v - 0.5) ** 2) * 3).ravel()
    vertices = np.stack([uv[:, 0] * 140 - 70, uv[:, 1] * 180 - 90, z], axis=1)
    i = np.arange(side - 1)
    a = (i[:, None] * side + i[None, :]).ravel()
    faces = np.concatenate(
        [np.stack([a, a + 1, a + side], 1), np.stack([a + 1, a + side + 1, a + side], 1)]
    )
    return vertices, faces, uv


def write_frames(folder: Path, n: int, side: int, size: int, rank: int, seed: int) -> list:
    rng = np.random.default_rng(seed)
    base, _, _ = grid(side)
    shape_modes = rng.normal(size=(rank, *base.shape)).astype(np.float32)
    texture_base = rng.uniform(80, 170, size=(size, size, 3)).astype(np.float32)
    texture_modes = rng.normal(size=(rank, size, size, 3)).astype(np.float32)
    scale = 1.0 / np.arange(1, rank + 1)
    paths = []
    for i in range(n):
        w = (rng.normal(size=rank) * scale).astype(np.float32)
        vertices = base + np.tensordot(w, shape_modes, 1) * 3.0
        vertices += rng.normal(size=base.shape) * 0.05
        texture = texture_base + np.tensordot(w, texture_modes, 1) * 15.0
        npz, png = folder / f"frame_{i:05d}.npz", folder / f"frame_{i:05d}.png"
        np.savez(npz, vertices=vertices.astype(np.float32))
        cv2.imwrite(str(png), np.clip(texture, 0, 255).astype(np.uint8)[..., ::-1])
        paths.append((npz, png))
    return paths


def build(paths: list, held_out: list, energy: float, out: Path, queue) -> None:
    from fourdface.io.aam import write_aam
    from fourdface.io.registered import RegisteredFrames
    from fourdface.io.rows import RowFiles
    from fourdface.model.aam import AAM

    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="fourdface-aam-") as tmp:
        model, _ = AAM.build(RegisteredFrames(paths), energy=energy, cache=RowFiles(tmp))
    seconds = time.perf_counter() - start
    write_aam(out, model)
    test = RegisteredFrames(held_out)
    shapes = np.concatenate(list(test.shapes()))
    maps = np.concatenate(list(test.textures()))
    start = time.perf_counter()
    b = model.project(shapes, maps)
    project_s = (time.perf_counter() - start) / len(shapes)
    vertices, textures = model.unproject(b)
    from fourdface.model.procrustes import similarity_to

    aligned = np.stack([similarity_to(s, model.reference).apply(s) for s in shapes])
    error_mm = float(np.linalg.norm(aligned - vertices, axis=2).mean())
    texel = float(np.sqrt(((textures.astype(float) - maps) ** 2).mean()))
    queue.put(
        {
            "build_s": seconds,
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            "shape_modes": len(model.shape.variances),
            "texture_modes": len(model.texture.variances),
            "combined_modes": model.n_params,
            "project_ms_per_frame": 1000 * project_s,
            "held_out_vertex_error_mm": error_mm,
            "held_out_texture_rms": texel,
            "model_mb": out.stat().st_size / 2**20,
        }
    )


def render_speed(model_path: Path, side: int, frames: int, size: int) -> float:
    from fourdface.io.aam import read_aam
    from fourdface.render.scene import Camera, SceneRenderer

    model = read_aam(model_path)
    _, faces, uv = grid(side)
    rng = np.random.default_rng(1)
    b = rng.normal(size=(frames, model.n_params)) * model.standard_deviations
    vertices, maps = model.unproject(b)
    with SceneRenderer(faces, uv, Camera.fit(vertices, (size, size))) as renderer:
        renderer.render(vertices[0], maps[0])
        start = time.perf_counter()
        for v, t in zip(vertices, maps, strict=True):
            renderer.render(v, t)
    return frames / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000)
    parser.add_argument("--held-out", type=int, default=50)
    parser.add_argument("--side", type=int, default=55, help="grid side: side^2 vertices")
    parser.add_argument("--texture", type=int, default=256)
    parser.add_argument("--rank", type=int, default=40)
    parser.add_argument("--energy", type=float, default=0.95)
    parser.add_argument("--render-frames", type=int, default=100)
    parser.add_argument("--render-size", type=int, default=512)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        start = time.perf_counter()
        paths = write_frames(
            folder, args.frames + args.held_out, args.side, args.texture, args.rank, args.seed
        )
        write_s = time.perf_counter() - start
        queue = mp.get_context("spawn").Queue()
        child = mp.get_context("spawn").Process(
            target=build,
            args=(
                paths[: args.frames],
                paths[args.frames :],
                args.energy,
                folder / "aam.npz",
                queue,
            ),
        )
        child.start()
        result = queue.get()
        child.join()
        fps = render_speed(folder / "aam.npz", args.side, args.render_frames, args.render_size)
    data_mb = args.frames * (args.side**2 * 12 + args.texture**2 * 3) / 2**20
    print("| frames | vertices | texture | data (float32/uint8) MB | writing s |")
    print("|---|---|---|---|---|")
    print(f"| {args.frames} | {args.side**2} | {args.texture}^2 | {data_mb:.0f} | {write_s:.1f} |")
    print()
    print("| " + " | ".join(result) + f" | render fps ({args.render_size}^2) |")
    print("|" + "---|" * (len(result) + 1))
    print("| " + " | ".join(f"{v:.3g}" for v in result.values()) + f" | {fps:.1f} |")


if __name__ == "__main__":
    main()
