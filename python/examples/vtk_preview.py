"""Draws one snapshot from the ParaView files `sandquake export` writes, read back with meshio:
the pores coloured by excess pressure, the contacts as force chains, the particles as circles.
What ParaView shows, without ParaView (docs/paraview.md).

    sandquake export OUT.h5 --vtk DIR
    python python/examples/vtk_preview.py DIR [--snapshot 10] [--out docs/figures/paraview_preview.png]
"""

from __future__ import annotations

import argparse
import pathlib
import xml.etree.ElementTree as ET

import meshio
import numpy as np
from matplotlib.collections import LineCollection, PatchCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.patches import Circle


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--snapshot", type=int, default=-1, help="index in the PVD collection (-1: the last)")
    ap.add_argument("--out", default="paraview_preview.png")
    a = ap.parse_args()
    d = pathlib.Path(a.dir)
    entries = ET.parse(d / "particles.pvd").getroot().findall("./Collection/DataSet")
    entry = entries[a.snapshot]
    t, name = float(entry.get("timestep")), entry.get("file").removeprefix("particles_")
    p = meshio.read(d / f"particles_{name}")
    xy = p.points[:, :2] * 1e3
    fig = Figure(figsize=(10, 4.5))
    ax = fig.subplots()
    if (d / f"pores_{name}").exists():
        q = meshio.read(d / f"pores_{name}")
        polys = [xy[c] for block in q.cells for c in block.data]
        u = np.concatenate(q.cell_data["pressure"])
        lim = max(np.abs(u).max(), 1e-300)
        pc = PolyCollection(polys, array=u, cmap="coolwarm", edgecolors="none")
        pc.set_clim(-lim, lim)
        ax.add_collection(pc)
        fig.colorbar(pc, ax=ax, label="excess pore pressure (N/m)")
    ax.add_collection(PatchCollection([Circle(c, r * 1e3) for c, r in zip(xy, p.point_data["radius"])], facecolors="none", edgecolors="0.3", linewidths=0.3))
    c = meshio.read(d / f"contacts_{name}")
    f = c.cell_data["normal_force"][0]
    lines = c.cells_dict["line"]
    ax.add_collection(LineCollection(xy[lines], linewidths=3.0 * np.abs(f) / max(np.abs(f).max(), 1e-300), colors="k"))
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x (mm)")
    ax.set_ylabel("z (mm)")
    ax.set_title(f"{d.name}: t = {t:.3f} s, from the VTU files ({len(xy)} particles, {len(lines)} contacts)")
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
