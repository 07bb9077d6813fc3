"""
The mesh for ParaView, read back with meshio
============================================

``leafspring mesh`` writes the beam mesh of a spring file as a VTK unstructured grid (``mesh.vtu``, the
default) or XDMF (``--format xdmf``): one line cell per beam element, with each element's ``thickness`` [m]
and ``leaf`` (1 = the main leaf) as cell data. ParaView opens either file directly; here we read them back
with `meshio <https://github.com/nschloe/meshio>`_ and draw what ParaView would show.

``leafspring cyclic --export-vtk`` and ``impact --export-vtk`` write the deformed mesh over time as an XDMF
time series on the same mesh (``cyclic.xdmf``), for an animation in ParaView.
"""

# %%
# Two meshes
# ----------
# The reference spring (symmetric: the half model, written mirrored so that the file shows the whole
# spring) and the shipped whole-spring example with eyes, a pin and a shackle.
import matplotlib.pyplot as plt
import meshio
import numpy as np
from matplotlib.collections import LineCollection
from _run import ROOT, WORK, leafspring

work = WORK / "mesh"
leafspring("mesh", "--out", work / "reference")
shackle = ROOT / "leafspring" / "data" / "wagon-spring-nip-shackle.toml"
leafspring("mesh", "--spring", shackle, "--format", "xdmf", "--out", work / "nip_shackle")

ref = meshio.read(work / "reference" / "mesh.vtu")
nip = meshio.read(work / "nip_shackle" / "mesh.xdmf")
for name, m in (("reference (mesh.vtu)", ref), ("nip and shackle (mesh.xdmf)", nip)):
    lines = m.cells_dict["line"]
    leaf_ids = sorted(int(k) for k in set(np.concatenate(m.cell_data["leaf"])))
    print(f"{name}: {len(m.points)} points, {len(lines)} line cells, cell data {sorted(m.cell_data)}, "
          f"leaf ids {leaf_ids}")

# %%
# Leaf ids 1, 2, ... are the leaves from the main leaf down (an eye's offset element belongs to the main
# leaf); 0 marks the pin-ended links that are not leaves: a shackle, and with ``clamp_x = "free"`` the frame
# link between the supports.

# %%
# The mesh coloured by thickness
# ------------------------------
# In ParaView: colour by the cell data ``thickness`` (a *Tube* filter with *Vary radius: by scalar* gives
# the leaves their depth). The vertical scale is stretched 5 times here. In the second spring the eyes are
# short rigid-like offset elements (a steel section as thick as the offset is long: the top of the colour
# scale), the rear support is the shackle link up to its frame pin, and the long diagonal is the frame link
# from the front pin to that frame pin (``clamp_x = "free"``).


def draw(ax, m, title):
    seg = m.points[m.cells_dict["line"]][:, :, :2] * 1e3
    seg[:, :, 1] *= 5.0
    h = np.concatenate(m.cell_data["thickness"]) * 1e3
    lc = LineCollection(seg, array=h, cmap="viridis", linewidths=2.5)
    ax.add_collection(lc)
    ax.autoscale()
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("5 x y [mm]")
    return lc


fig, axs = plt.subplots(2, 1, figsize=(9, 6.4))
for ax, m, title in ((axs[0], ref, "reference spring (mesh.vtu)"),
                     (axs[1], nip, "wagon spring with nip, eyes, pin and shackle (mesh.xdmf)")):
    lc = draw(ax, m, title)
    fig.colorbar(lc, ax=ax, label="thickness [mm]", shrink=0.8)
fig.tight_layout()

# %%
# The thickness along each leaf
# -----------------------------
# The cell data per leaf against the element's centre: the parabolic taper of the reference spring's
# leaves from the clamp down to the tip thickness; at the tips of leaves 2 and 3 the steel liner, meshed as
# part of its leaf's section (leaf and pad as one rectangle, :doc:`/physics`).
fig, ax = plt.subplots(figsize=(7, 3.6))
lines = ref.cells_dict["line"]
xc = ref.points[lines][:, :, 0].mean(axis=1) * 1e3
h = np.concatenate(ref.cell_data["thickness"]) * 1e3
leaf = np.concatenate(ref.cell_data["leaf"]).astype(int)
for k in sorted(set(leaf)):
    sel = np.flatnonzero(leaf == k)
    sel = sel[np.argsort(xc[sel])]
    ax.plot(xc[sel], h[sel], ".-", ms=3, label=f"leaf {k}")
ax.set_xlabel("element centre x [mm]")
ax.set_ylabel("thickness [mm]")
ax.legend()
fig.tight_layout()
