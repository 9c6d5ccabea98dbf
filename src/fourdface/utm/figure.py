"""The figure of thesis Figs. 4.7 / 4.20: raw atlas, flattened mesh, UTM, cleaned render."""

from __future__ import annotations

from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from fourdface.io.obj import read_obj
from fourdface.mesh import count_topology
from fourdface.render import render_textured_mesh


def utm_figure(
    raw_obj: str | Path, cleaned_obj: str | Path, out_png: str | Path, out_csv: str | Path
) -> pd.DataFrame:
    """Draw one frame before and after pre-processing.

    Panels: the raw multi-view texture atlas, the flattened cleaned mesh (its uv
    triangulation in the unit square), the Unified Texture Map, and a render of the cleaned
    mesh textured with its UTM.

    Parameters
    ----------
    raw_obj, cleaned_obj
        The raw frame and its cleaned OBJ (with the UTM as its texture).
    out_png, out_csv
        The figure, and the topology of both meshes (the data behind it).

    Returns
    -------
    pandas.DataFrame
        One row per mesh (raw, cleaned) of :func:`fourdface.mesh.count_topology` counts.
    """
    raw, cleaned = read_obj(raw_obj), read_obj(cleaned_obj)
    table = pd.DataFrame(
        [
            {"mesh": "raw", **count_topology(raw).to_dict()},
            {"mesh": "cleaned", **count_topology(cleaned).to_dict()},
        ]
    )
    fig = Figure(figsize=(16, 4.4))
    axes = fig.subplots(1, 4)
    axes[0].imshow(raw.texture)
    axes[0].set_title("raw multi-view atlas", fontsize=9)
    uv = cleaned.texcoords
    axes[1].triplot(uv[:, 0], uv[:, 1], cleaned.faces, linewidth=0.2, color="0.2")
    axes[1].set_aspect("equal")
    axes[1].set_title(f"flattened cleaned mesh ({len(cleaned.faces)} faces)", fontsize=9)
    axes[2].imshow(cleaned.texture)
    axes[2].set_title(f"unified texture map ({cleaned.texture.shape[0]} px)", fontsize=9)
    axes[3].imshow(
        render_textured_mesh(
            cleaned.vertices, cleaned.faces, cleaned.corner_uv, cleaned.texture, size=(400, 440)
        )
    )
    axes[3].set_title("cleaned mesh with its UTM", fontsize=9)
    for ax in axes:
        ax.axis("off")
    counts = table.set_index("mesh")
    fig.suptitle(
        f"{Path(raw_obj).name}: {counts.loc['raw', 'vertices']} v lines, "
        f"{counts.loc['raw', 'components']} components, "
        f"{counts.loc['raw', 'non_manifold_edges']} non-manifold edges and "
        f"{counts.loc['raw', 'non_manifold_vertices']} vertices before; "
        f"{counts.loc['cleaned', 'vertices']} vertices, one manifold component after",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    Path(out_png).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_png, dpi=110)
    table.to_csv(out_csv, index=False)
    return table
